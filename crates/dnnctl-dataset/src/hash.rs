//! The manifest's provenance hash of every input file, hex: BLAKE3 by default, SHA-256 on
//! request ([`ProvenanceHash`]).
//!
//! Why it is shaped this way: on a 2 GB bag this hash was most of ingest's CPU time. The `sha2`
//! crate already picks the CPU's SHA extensions at run time (`cpufeatures`; SHA-NI on x86-64):
//! 1,415 MB/s of CPU here on bytes in memory, OpenSSL's 1,426 MB/s, so SHA-256 alone is about 0.7 s
//! of CPU per GB and does not keep up with a fast disk. BLAKE3 (the `blake3` crate, its
//! AVX2/AVX-512 code picked at run time) is faster on every host measured: 2,514 against
//! 1,140-1,164 MB/s of one core on one, 1,430 against 1,130 on a Zen 3 without AVX-512 (where
//! ingest's CPU per GB fell 12-29 %), hence the default. What cost besides the hash was the read
//! buffer: a 1 MiB buffer does not stay in the core's cache, so the kernel's copy into it and the
//! hash's pass over it both went to memory (742 MB/s of CPU for the whole read-and-hash with
//! SHA-256). A [`BUFFER_BYTES`] buffer stays in cache: 1,189 MB/s, as fast as hashing a memory map
//! of the file in place (1,206 MB/s) without a map's SIGBUS when another process truncates the file
//! (measurements in docs/benchmarks.md). [`file_digest_until`] takes a stop flag, for a hash run on
//! its own thread beside the decoder (`dnnctl-ingest`), so a decode that fails does not wait for
//! the hash of its file.

use std::io::Read;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use sha2::{Digest, Sha256};

use crate::DatasetError;

/// The hash the manifest records of each input file (`files[].blake3` or `files[].sha256`):
/// `b3sum FILE` or `sha256sum FILE` checks it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ProvenanceHash {
    /// BLAKE3 (256-bit), faster than SHA-256 per core on every host measured (module doc).
    #[default]
    Blake3,
    /// SHA-256, for tools that know no other.
    Sha256,
}

impl ProvenanceHash {
    pub const ALL: [ProvenanceHash; 2] = [ProvenanceHash::Blake3, ProvenanceHash::Sha256];

    /// The manifest's field name, as the command line spells it too.
    pub fn name(self) -> &'static str {
        match self {
            ProvenanceHash::Blake3 => "blake3",
            ProvenanceHash::Sha256 => "sha256",
        }
    }

    /// The hash whose [`ProvenanceHash::name`] is `name`.
    pub fn from_name(name: &str) -> Option<ProvenanceHash> {
        ProvenanceHash::ALL.into_iter().find(|h| h.name() == name)
    }
}

/// The read buffer: small enough to stay in a core's L2 cache between the kernel's copy
/// and the hash (64-128 KiB measured best here, 256 KiB and 1 MiB a third slower).
pub const BUFFER_BYTES: usize = 128 << 10;

/// The SHA-256 of `bytes`, hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

/// The SHA-256 (hex) and size of a file, read as a stream.
pub fn sha256_file(path: &Path) -> Result<(String, u64), DatasetError> {
    sha256_file_until(path, &AtomicBool::new(false))
}

/// [`sha256_file`], given up with [`DatasetError::Stopped`] once `stop` is set.
pub fn sha256_file_until(path: &Path, stop: &AtomicBool) -> Result<(String, u64), DatasetError> {
    file_digest_until(path, ProvenanceHash::Sha256, stop)
}

/// The BLAKE3 of `bytes`, hex.
pub fn blake3_hex(bytes: &[u8]) -> String {
    blake3::hash(bytes).to_hex().to_string()
}

/// The `hash` (hex) and size of a file, read as a stream through one [`BUFFER_BYTES`] buffer;
/// given up with [`DatasetError::Stopped`] once `stop` is set.
pub fn file_digest_until(
    path: &Path,
    hash: ProvenanceHash,
    stop: &AtomicBool,
) -> Result<(String, u64), DatasetError> {
    match hash {
        ProvenanceHash::Sha256 => {
            let mut h = Sha256::new();
            let n = read_through(path, stop, |b| h.update(b))?;
            Ok((hex(&h.finalize()), n))
        }
        ProvenanceHash::Blake3 => {
            let mut h = blake3::Hasher::new();
            let n = read_through(path, stop, |b| {
                h.update(b);
            })?;
            Ok((h.finalize().to_hex().to_string(), n))
        }
    }
}

/// Feeds the file's bytes to `sink` in order; the number of bytes.
fn read_through(
    path: &Path,
    stop: &AtomicBool,
    mut sink: impl FnMut(&[u8]),
) -> Result<u64, DatasetError> {
    let mut f = std::fs::File::open(path).map_err(|e| DatasetError::io(path, "opening", e))?;
    let mut buf = vec![0u8; BUFFER_BYTES];
    let mut n = 0u64;
    loop {
        if stop.load(Ordering::Relaxed) {
            return Err(DatasetError::Stopped {
                path: path.to_path_buf(),
            });
        }
        let k = f
            .read(&mut buf)
            .map_err(|e| DatasetError::io(path, "reading", e))?;
        if k == 0 {
            return Ok(n);
        }
        sink(&buf[..k]);
        n += k as u64;
    }
}

fn hex(digest: &[u8]) -> String {
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bytes(n: usize) -> Vec<u8> {
        (0..n).map(|i| (i * 131 % 251) as u8).collect()
    }

    #[test]
    fn a_file_hashes_to_the_hash_of_its_bytes_across_buffer_edges() {
        let dir = tempfile::tempdir().unwrap();
        for n in [0, 1, 64, 1000, BUFFER_BYTES, 2 * BUFFER_BYTES + 65] {
            let p = dir.path().join(format!("f{n}"));
            let b = bytes(n);
            std::fs::write(&p, &b).unwrap();
            assert_eq!(
                sha256_file(&p).unwrap(),
                (sha256_hex(&b), n as u64),
                "{n} bytes"
            );
        }
    }

    #[test]
    fn blake3_of_a_file_is_blake3_of_its_bytes_across_buffer_edges() {
        let dir = tempfile::tempdir().unwrap();
        let go = AtomicBool::new(false);
        for n in [0, 1, 1024, 1025, BUFFER_BYTES, 2 * BUFFER_BYTES + 65] {
            let p = dir.path().join(format!("f{n}"));
            let b = bytes(n);
            std::fs::write(&p, &b).unwrap();
            assert_eq!(
                file_digest_until(&p, ProvenanceHash::Blake3, &go).unwrap(),
                (blake3_hex(&b), n as u64),
                "{n} bytes"
            );
        }
    }

    #[test]
    fn blake3_known_answers() {
        // The reference implementation's (b3sum's) digests of "" and "abc".
        assert_eq!(
            blake3_hex(b""),
            "af1349b9f5f9a1a6a0404dea36dcc9499bcb25c9adc112b7cc9a93cae41f3262"
        );
        assert_eq!(
            blake3_hex(b"abc"),
            "6437b3ac38465133ffb63b75273a8db548c558465d79db03fd359c6cd5bd9d85"
        );
    }

    #[test]
    fn the_known_answer() {
        // FIPS 180-2's "abc".
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    #[test]
    fn a_set_stop_flag_gives_up_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("big");
        std::fs::write(&p, bytes(3 * BUFFER_BYTES)).unwrap();
        for hash in [ProvenanceHash::Sha256, ProvenanceHash::Blake3] {
            let e = file_digest_until(&p, hash, &AtomicBool::new(true)).unwrap_err();
            assert!(matches!(e, DatasetError::Stopped { .. }), "{e}");
            assert!(e.to_string().contains("big"), "{e}");
        }
    }

    #[test]
    fn a_missing_file_is_an_error_naming_it() {
        let e = sha256_file(Path::new("/nonexistent/dnnctl-hash-test")).unwrap_err();
        assert!(e.to_string().contains("dnnctl-hash-test"), "{e}");
    }
}
