use super::*;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("fileio-{name}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    dir
}

fn names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn write_atomic_replaces_and_leaves_no_temporary() {
    let dir = scratch("write");
    let path = dir.join("sub").join("a.txt");
    write_atomic(&path, b"one").unwrap();
    write_atomic(&path, b"two").unwrap();
    assert_eq!(fs::read(&path).unwrap(), b"two");
    assert_eq!(names(&dir.join("sub")), vec!["a.txt"]);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_failed_write_names_the_path_and_removes_its_temporary() {
    let dir = scratch("fail");
    fs::create_dir_all(dir.join("target")).unwrap();
    // Renaming a file over a non-empty folder fails.
    fs::write(dir.join("target").join("x"), b"x").unwrap();
    let err = write_atomic(&dir.join("target"), b"data").unwrap_err();
    assert!(err.to_string().contains("target"), "{err}");
    assert_eq!(names(&dir), vec!["target"]);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn io_errors_print_their_cause_once() {
    let err = read(Path::new("/nonexistent/fileio/file")).unwrap_err();
    assert!(std::error::Error::source(&err).is_none());
    let text = err.to_string();
    assert_eq!(text.matches("No such file").count(), 1, "{text}");
}

#[test]
fn json_round_trip_and_parse_errors_name_file_and_line() {
    let dir = scratch("json");
    let path = dir.join("v.json");
    write_json(&path, &vec![1u32, 2, 3]).unwrap();
    let back: Vec<u32> = read_json(&path).unwrap();
    assert_eq!(back, vec![1, 2, 3]);
    fs::write(&path, b"[1,\n2,\nx]").unwrap();
    let err = read_json::<Vec<u32>>(&path).unwrap_err().to_string();
    assert!(err.contains("v.json") && err.contains("line 3"), "{err}");
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn replace_dir_swaps_whole_folders() {
    let root = scratch("replace");
    let dir = root.join("ckpt");
    replace_dir(&dir, &[("a", &b"1"[..]), ("b", &b"2"[..])]).unwrap();
    replace_dir(&dir, &[("a", &b"3"[..])]).unwrap();
    assert_eq!(names(&dir), vec!["a"]);
    assert_eq!(fs::read(dir.join("a")).unwrap(), b"3");
    assert_eq!(names(&root), vec!["ckpt"]);
    fs::remove_dir_all(&root).unwrap();
}

#[test]
fn recover_dir_puts_back_a_retired_folder_and_removes_leftovers() {
    let root = scratch("recover");
    let dir = root.join("ckpt");
    // A kill between the two renames of `replace_dir`: the old folder is retired, the new
    // one still has its temporary name.
    fs::create_dir_all(root.join(".ckpt.old-41")).unwrap();
    fs::write(root.join(".ckpt.old-41").join("a"), b"old").unwrap();
    fs::create_dir_all(root.join(".ckpt.tmp-41")).unwrap();
    fs::write(root.join(".ckpt.tmp-7"), b"half").unwrap();
    fs::write(root.join(".other.tmp-7"), b"not ours").unwrap();
    assert!(recover_dir(&dir).unwrap());
    assert_eq!(fs::read(dir.join("a")).unwrap(), b"old");
    assert_eq!(names(&root), vec![".other.tmp-7", "ckpt"]);
    // Nothing left to do.
    assert!(!recover_dir(&dir).unwrap());
    // A folder that exists keeps its contents; its leftovers go.
    fs::create_dir_all(root.join(".ckpt.old-9")).unwrap();
    assert!(recover_dir(&dir).unwrap());
    assert_eq!(fs::read(dir.join("a")).unwrap(), b"old");
    assert!(!recover_dir(&root.join("missing").join("x")).unwrap());
    fs::remove_dir_all(&root).unwrap();
}

#[test]
fn siblings_are_recognised_by_name_and_pid() {
    let path = Path::new("runs/a/checkpoint");
    assert!(is_sibling(
        path,
        "old",
        Path::new("runs/a/.checkpoint.old-123")
    ));
    assert!(!is_sibling(
        path,
        "old",
        Path::new("runs/a/.checkpoint.old-")
    ));
    assert!(!is_sibling(
        path,
        "old",
        Path::new("runs/a/.checkpoint.old-1x")
    ));
    assert!(!is_sibling(
        path,
        "tmp",
        Path::new("runs/a/.checkpoint.old-12")
    ));
    assert_eq!(
        sibling(path, "tmp"),
        PathBuf::from(format!("runs/a/.checkpoint.tmp-{}", std::process::id()))
    );
}

#[test]
fn remove_temporaries_takes_only_temporary_names() {
    let dir = scratch("temporaries");
    fs::create_dir_all(dir.join(".ckpt.tmp-12")).unwrap();
    fs::write(dir.join(".meta.json.tmp-99"), b"half").unwrap();
    fs::write(dir.join("meta.json"), b"whole").unwrap();
    fs::write(dir.join(".hidden"), b"kept").unwrap();
    fs::write(dir.join("x.tmp-1"), b"kept").unwrap();
    assert_eq!(remove_temporaries(&dir).unwrap(), 2);
    assert_eq!(names(&dir), vec![".hidden", "meta.json", "x.tmp-1"]);
    assert_eq!(remove_temporaries(&dir.join("absent")).unwrap(), 0);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_locked_folder_is_refused_naming_the_holder_until_the_lock_is_dropped() {
    let dir = scratch("lock");
    let lock_file = dir.join(".lock");
    let held = FolderLock::acquire(&dir, &lock_file).unwrap();
    let err = FolderLock::acquire(&dir, &lock_file).unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains(&dir.display().to_string())
            && text.contains(&format!("process {}", std::process::id())),
        "{text}"
    );
    drop(held);
    let again = FolderLock::acquire(&dir, &lock_file).unwrap();
    drop(again);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_staged_folder_replaces_the_old_one_whole() {
    let dir = scratch("swap");
    let out = dir.join("out");
    fs::create_dir_all(&out).unwrap();
    fs::write(out.join("old.txt"), b"old").unwrap();
    let staged = sibling(&out, "tmp");
    fs::create_dir_all(&staged).unwrap();
    fs::write(staged.join("new.txt"), b"new").unwrap();
    swap_in_dir(&staged, &out).unwrap();
    assert_eq!(names(&out), vec!["new.txt"]);
    assert_eq!(names(&dir), vec!["out"]);
    fs::remove_dir_all(&dir).unwrap();
}
