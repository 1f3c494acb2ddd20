//! A checksum and a framed binary format for the learner's files.
//!
//! A framed file is `magic`, then sections of `u64 length + bytes`, then the FNV-1a 64-bit
//! checksum of everything before it. A reader checks the magic, every length and the
//! checksum, so a truncated, damaged or foreign file is an error naming the file.

use std::path::Path;

use crate::error::{Result, SacError};

/// FNV-1a, 64 bits: detects damage (not tampering).
pub(crate) fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        hash ^= u64::from(b);
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    hash
}

/// Builds a framed file in memory.
pub(crate) struct FramedWriter {
    bytes: Vec<u8>,
}

impl FramedWriter {
    pub(crate) fn new(magic: &[u8]) -> Self {
        Self {
            bytes: magic.to_vec(),
        }
    }

    pub(crate) fn section(&mut self, data: &[u8]) {
        self.bytes
            .extend_from_slice(&(data.len() as u64).to_le_bytes());
        self.bytes.extend_from_slice(data);
    }

    pub(crate) fn finish(mut self) -> Vec<u8> {
        let hash = fnv1a64(&self.bytes);
        self.bytes.extend_from_slice(&hash.to_le_bytes());
        self.bytes
    }
}

/// Reads the sections of a framed file, after checking its magic and checksum.
pub(crate) struct FramedReader<'a> {
    path: &'a Path,
    rest: &'a [u8],
}

impl<'a> FramedReader<'a> {
    /// `what` names the expected kind of file in the error ("a SAC policy file").
    pub(crate) fn new(path: &'a Path, bytes: &'a [u8], magic: &[u8], what: &str) -> Result<Self> {
        if bytes.len() < magic.len() + 8 || !bytes.starts_with(magic) {
            return Err(SacError::checkpoint(
                path,
                format!("not {what} (wrong magic bytes or too short)"),
            ));
        }
        let (body, tail) = bytes.split_at(bytes.len() - 8);
        let stored = u64::from_le_bytes(tail.try_into().unwrap_or_default());
        if fnv1a64(body) != stored {
            return Err(SacError::checkpoint(
                path,
                "checksum mismatch: the file is damaged or truncated",
            ));
        }
        Ok(Self {
            path,
            rest: &body[magic.len()..],
        })
    }

    pub(crate) fn section(&mut self, name: &str) -> Result<&'a [u8]> {
        let short = || SacError::checkpoint(self.path, format!("section `{name}` is truncated"));
        if self.rest.len() < 8 {
            return Err(short());
        }
        let (len, rest) = self.rest.split_at(8);
        let len = usize::try_from(u64::from_le_bytes(len.try_into().unwrap_or_default()))
            .map_err(|_| short())?;
        if rest.len() < len {
            return Err(short());
        }
        let (data, rest) = rest.split_at(len);
        self.rest = rest;
        Ok(data)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn framed_round_trip_and_damage() {
        let mut w = FramedWriter::new(b"TEST1\n");
        w.section(b"hello");
        w.section(&[1, 2, 3]);
        let bytes = w.finish();
        let path = Path::new("x.bin");
        let mut r = FramedReader::new(path, &bytes, b"TEST1\n", "a test file").unwrap();
        assert_eq!(r.section("a").unwrap(), b"hello");
        assert_eq!(r.section("b").unwrap(), &[1, 2, 3]);
        assert!(r.section("c").is_err());

        let mut damaged = bytes.clone();
        damaged[8] ^= 1;
        let err = FramedReader::new(path, &damaged, b"TEST1\n", "a test file")
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("x.bin") && err.contains("checksum"), "{err}");
        let err = FramedReader::new(path, &bytes, b"OTHER\n", "a policy file")
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("not a policy file"), "{err}");
    }
}
