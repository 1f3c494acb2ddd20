//! fileio: the one way this workspace writes files.
//!
//! What it is for: replacing a file or a folder so that a reader, or a run killed at any
//! instant, sees either the old version or the new one and never half of one; reading and
//! writing JSON files with errors that name the path.
//! What it is not for: append-only logs (a metrics log is appended line by line).
//!
//! A file is replaced by writing a temporary sibling (`.NAME.tmp-PID`), syncing it to disk,
//! renaming it over the target and syncing the folder, so the rename itself survives a power
//! loss. The temporary file is removed when any step fails.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Serialize;
use serde::de::DeserializeOwned;

/// A file operation that failed, with the path it failed on.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The operating system refused an operation.
    #[error("{}: {cause}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The operating system's error (part of the message, so not also a `source()`).
        cause: std::io::Error,
    },
    /// A JSON file could not be parsed or a value could not be written as JSON.
    #[error("{}: {problem}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// What is wrong, with line and column for a parse error.
        problem: String,
    },
}

impl FileError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, cause: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            cause,
        }
    }

    /// The path the operation failed on.
    pub fn path(&self) -> &Path {
        match self {
            Self::Io { path, .. } | Self::Json { path, .. } => path,
        }
    }
}

/// Result with [`FileError`].
pub type Result<T, E = FileError> = std::result::Result<T, E>;

/// The folder `path` lives in (`.` for a bare file name).
fn parent_of(path: &Path) -> &Path {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    }
}

/// A sibling of `path` named `.NAME.SUFFIX-PID`, for temporary and retired copies.
pub fn sibling(path: &Path, suffix: &str) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "file".into(), |n| n.to_string_lossy().into_owned());
    parent_of(path).join(format!(".{name}.{suffix}-{}", std::process::id()))
}

/// Whether `candidate` is a sibling of `path` made by [`sibling`] with `suffix` (by any
/// process).
pub fn is_sibling(path: &Path, suffix: &str, candidate: &Path) -> bool {
    let (Some(name), Some(other)) = (path.file_name(), candidate.file_name()) else {
        return false;
    };
    let prefix = format!(".{}.{suffix}-", name.to_string_lossy());
    let other = other.to_string_lossy();
    other
        .strip_prefix(&prefix)
        .is_some_and(|pid| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()))
}

/// Syncs a folder, so that renames and new entries in it are on disk.
pub fn sync_dir(dir: &Path) -> Result<()> {
    fs::File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(|e| FileError::io(dir, e))
}

/// Creates `dir` and its parents if needed.
pub fn create_dir_all(dir: &Path) -> Result<()> {
    fs::create_dir_all(dir).map_err(|e| FileError::io(dir, e))
}

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, synced, renamed
/// over `path`, then the folder synced. Creates the folder when needed; removes the temporary
/// file when a step fails.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = parent_of(path);
    create_dir_all(dir)?;
    let tmp = sibling(path, "tmp");
    let written = (|| -> std::io::Result<()> {
        let mut file = fs::File::create(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()
    })();
    if let Err(e) = written {
        let _ = fs::remove_file(&tmp);
        return Err(FileError::io(&tmp, e));
    }
    if let Err(e) = fs::rename(&tmp, path) {
        let _ = fs::remove_file(&tmp);
        return Err(FileError::io(path, e));
    }
    sync_dir(dir)
}

/// Writes every `(name, bytes)` into a new folder and puts it in place of `dir` (replacing
/// an old one). The new folder is complete and synced before it is renamed in; a process
/// killed between the two renames leaves the old folder as a retired sibling, which
/// [`recover_dir`] puts back.
pub fn replace_dir(dir: &Path, files: &[(&str, &[u8])]) -> Result<()> {
    let parent = parent_of(dir);
    create_dir_all(parent)?;
    let tmp = sibling(dir, "tmp");
    if tmp.exists() {
        fs::remove_dir_all(&tmp).map_err(|e| FileError::io(&tmp, e))?;
    }
    let filled = (|| -> Result<()> {
        create_dir_all(&tmp)?;
        for (name, bytes) in files {
            let path = tmp.join(name);
            let mut file = fs::File::create(&path).map_err(|e| FileError::io(&path, e))?;
            file.write_all(bytes)
                .and_then(|()| file.sync_all())
                .map_err(|e| FileError::io(&path, e))?;
        }
        sync_dir(&tmp)
    })();
    if let Err(e) = filled {
        let _ = fs::remove_dir_all(&tmp);
        return Err(e);
    }
    swap_in_dir(&tmp, dir)
}

/// Puts the complete folder `staged` in place of `dir` (replacing an old one whole): the old
/// folder is retired to a sibling, `staged` renamed to `dir`, the parent synced and the old
/// folder removed. A process killed between the two renames leaves the old folder as a
/// retired sibling, which [`recover_dir`] puts back.
pub fn swap_in_dir(staged: &Path, dir: &Path) -> Result<()> {
    let parent = parent_of(dir);
    let old = sibling(dir, "old");
    let had_old = dir.exists();
    if had_old {
        fs::rename(dir, &old).map_err(|e| FileError::io(dir, e))?;
    }
    fs::rename(staged, dir).map_err(|e| FileError::io(dir, e))?;
    sync_dir(parent)?;
    if had_old {
        fs::remove_dir_all(&old).map_err(|e| FileError::io(&old, e))?;
    }
    Ok(())
}

/// An exclusive lock on a folder, held until it is dropped or the process ends in any way
/// (the operating system releases it): a lock file whose lock a second process cannot take.
#[derive(Debug)]
pub struct FolderLock {
    /// The locked file, kept open while the lock is held.
    _file: fs::File,
}

/// Why a folder could not be locked.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Another process holds the lock.
    #[error("{} is in use by another process{}", folder.display(), holder.map(|p| format!(" (process {p})")).unwrap_or_default())]
    Held {
        /// The folder.
        folder: PathBuf,
        /// The process that holds it, as it wrote itself into the lock file.
        holder: Option<u32>,
    },
    /// The lock file could not be opened or locked.
    #[error(transparent)]
    File(#[from] FileError),
}

impl FolderLock {
    /// Locks `folder` through the lock file `lock_file` (created, with its folder, if needed),
    /// writing this process's id into it; fails at once when another process holds it.
    pub fn acquire(folder: &Path, lock_file: &Path) -> Result<Self, LockError> {
        use std::io::{Read, Seek};
        create_dir_all(parent_of(lock_file))?;
        let mut file = fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(lock_file)
            .map_err(|e| FileError::io(lock_file, e))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(fs::TryLockError::WouldBlock) => {
                let mut text = String::new();
                let _ = file.read_to_string(&mut text);
                return Err(LockError::Held {
                    folder: folder.to_path_buf(),
                    holder: text.trim().parse().ok(),
                });
            }
            Err(fs::TryLockError::Error(e)) => return Err(FileError::io(lock_file, e).into()),
        }
        file.set_len(0)
            .and_then(|()| file.rewind())
            .and_then(|()| write!(file, "{}", std::process::id()))
            .map_err(|e| FileError::io(lock_file, e))?;
        Ok(Self { _file: file })
    }
}

/// Repairs what a process killed inside [`replace_dir`] or [`write_atomic`] left beside `dir`:
/// a retired old folder is put back when `dir` itself is missing, and every temporary or
/// retired sibling is removed. Returns whether anything was changed.
pub fn recover_dir(dir: &Path) -> Result<bool> {
    let parent = parent_of(dir);
    let entries = match fs::read_dir(parent) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(false),
        Err(e) => return Err(FileError::io(parent, e)),
    };
    let mut retired = Vec::new();
    let mut temporary = Vec::new();
    for entry in entries {
        let path = entry.map_err(|e| FileError::io(parent, e))?.path();
        if is_sibling(dir, "old", &path) {
            retired.push(path);
        } else if is_sibling(dir, "tmp", &path) {
            temporary.push(path);
        }
    }
    retired.sort();
    let mut changed = false;
    if !dir.exists()
        && let Some(old) = retired.pop()
    {
        fs::rename(&old, dir).map_err(|e| FileError::io(&old, e))?;
        changed = true;
    }
    for path in retired.into_iter().chain(temporary) {
        let removed = if path.is_dir() {
            fs::remove_dir_all(&path)
        } else {
            fs::remove_file(&path)
        };
        removed.map_err(|e| FileError::io(&path, e))?;
        changed = true;
    }
    if changed {
        sync_dir(parent)?;
    }
    Ok(changed)
}

/// Removes the temporary files and folders that [`write_atomic`] and [`replace_dir`] of a
/// killed process left in `dir` (names `.NAME.tmp-PID`). Only for folders that one process
/// writes at a time. Returns how many were removed.
pub fn remove_temporaries(dir: &Path) -> Result<usize> {
    let entries = match fs::read_dir(dir) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(0),
        Err(e) => return Err(FileError::io(dir, e)),
    };
    let mut removed = 0;
    for entry in entries {
        let path = entry.map_err(|e| FileError::io(dir, e))?.path();
        let name = path.file_name().unwrap_or_default().to_string_lossy();
        let temporary = name.starts_with('.')
            && name.rsplit_once(".tmp-").is_some_and(|(stem, pid)| {
                stem.len() > 1 && !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit())
            });
        if temporary {
            let result = if path.is_dir() {
                fs::remove_dir_all(&path)
            } else {
                fs::remove_file(&path)
            };
            result.map_err(|e| FileError::io(&path, e))?;
            removed += 1;
        }
    }
    Ok(removed)
}

/// Reads a whole file.
pub fn read(path: &Path) -> Result<Vec<u8>> {
    fs::read(path).map_err(|e| FileError::io(path, e))
}

/// Reads a JSON file into `T`; a parse error names the file, line and column.
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let bytes = read(path)?;
    serde_json::from_slice(&bytes).map_err(|e| FileError::Json {
        path: path.to_path_buf(),
        problem: e.to_string(),
    })
}

/// `value` as pretty-printed JSON bytes.
pub fn to_json(path: &Path, value: &impl Serialize) -> Result<Vec<u8>> {
    serde_json::to_vec_pretty(value).map_err(|e| FileError::Json {
        path: path.to_path_buf(),
        problem: e.to_string(),
    })
}

/// Writes `value` as pretty-printed JSON to `path`, atomically.
pub fn write_json(path: &Path, value: &impl Serialize) -> Result<()> {
    write_atomic(path, &to_json(path, value)?)
}

#[cfg(test)]
mod tests;
