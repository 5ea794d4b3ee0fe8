//! The manifest's record of each input file (path, BLAKE3 or SHA-256, size), hashed on a
//! thread of its own while the log is decoded.
//!
//! Why: on a big bag the hash of every byte was ingest's largest cost, and it ran before the
//! decode, so the two took their sum. Now the hasher and the decoder read the same file at
//! the same time (from the page cache: a file is read from disk once, by whichever is ahead)
//! and take about the longer of the two. A decode that fails stops the hash; a hash that fails
//! for itself (the file cannot be opened or read) is the error, as when it ran first.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use dnnctl_dataset::{DatasetError, ProvenanceHash, SourceFile};

use crate::IngestError;

/// Runs `decode` on this thread and hashes `files` (those that exist) on another; the decoded
/// value and the files' records, in the order given.
pub(crate) fn beside<T>(
    files: &[PathBuf],
    hash: ProvenanceHash,
    decode: impl FnOnce() -> Result<T, IngestError>,
) -> Result<(T, Vec<SourceFile>), IngestError> {
    let stop = AtomicBool::new(false);
    let (decoded, hashed) = std::thread::scope(|scope| {
        let hasher = std::thread::Builder::new()
            .name("dnnctl-hash".into())
            .spawn_scoped(scope, || checksum(files, hash, &stop));
        let decoded = decode();
        if decoded.is_err() {
            stop.store(true, Ordering::Relaxed);
        }
        let hashed = match hasher {
            Ok(h) => h
                .join()
                .unwrap_or_else(|panic| std::panic::resume_unwind(panic)),
            // No thread to be had: hashed here, after the decode.
            Err(_) => checksum(files, hash, &stop),
        };
        (decoded, hashed)
    });
    match (decoded, hashed) {
        (Ok(d), Ok(files)) => Ok((d, files)),
        (Err(e), Ok(_) | Err(DatasetError::Stopped { .. })) => Err(e),
        (_, Err(e)) => Err(e.into()),
    }
}

/// Each existing file's path, digest and size; gives up once `stop` is set.
fn checksum(
    files: &[PathBuf],
    hash: ProvenanceHash,
    stop: &AtomicBool,
) -> Result<Vec<SourceFile>, DatasetError> {
    files
        .iter()
        .filter(|f| f.exists())
        .map(|f| {
            let (digest, bytes) = dnnctl_dataset::file_digest_until(f, hash, stop)?;
            Ok(SourceFile::new(
                f.display().to_string(),
                hash,
                digest,
                bytes,
            ))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_files() -> (tempfile::TempDir, Vec<PathBuf>) {
        let dir = tempfile::tempdir().unwrap();
        let files: Vec<PathBuf> = ["a.bin", "b.bin"]
            .iter()
            .map(|n| dir.path().join(n))
            .collect();
        std::fs::write(&files[0], b"abc").unwrap();
        std::fs::write(&files[1], vec![7u8; 3 << 20]).unwrap();
        (dir, files)
    }

    #[test]
    fn the_records_are_the_files_hashes_in_order_beside_the_value() {
        let (_dir, files) = two_files();
        let (v, recs) = beside(&files, ProvenanceHash::Sha256, || Ok(42)).unwrap();
        assert_eq!(v, 42);
        let want: Vec<(Option<String>, u64)> = files
            .iter()
            .map(|f| dnnctl_dataset::sha256_file(f).unwrap())
            .map(|(d, n)| (Some(d), n))
            .collect();
        let got: Vec<(Option<String>, u64)> =
            recs.iter().map(|r| (r.sha256.clone(), r.bytes)).collect();
        assert_eq!(got, want);
        assert!(recs.iter().all(|r| r.blake3.is_none()));
        assert_eq!(recs[1].path, files[1].display().to_string());
        let (_, recs) = beside(&files, ProvenanceHash::Blake3, || Ok(())).unwrap();
        for (r, f) in recs.iter().zip(&files) {
            let want = dnnctl_dataset::blake3_hex(&std::fs::read(f).unwrap());
            assert_eq!(r.digest(), Some((ProvenanceHash::Blake3, want.as_str())));
            assert!(r.sha256.is_none());
        }
    }

    #[test]
    fn a_failed_decode_is_the_error_not_the_stopped_hash() {
        let (_dir, files) = two_files();
        let e = beside(
            &files,
            ProvenanceHash::default(),
            || -> Result<(), IngestError> {
                Err(IngestError::invalid(
                    files[0].clone(),
                    "no pose topic".into(),
                ))
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("no pose topic"), "{e}");
    }

    #[test]
    fn an_unreadable_file_is_the_hashs_error_as_before() {
        let (dir, mut files) = two_files();
        let d = dir.path().join("a directory");
        std::fs::create_dir(&d).unwrap();
        files.push(d.clone());
        let e = beside(&files, ProvenanceHash::default(), || Ok(())).unwrap_err();
        assert!(e.to_string().contains("a directory"), "{e}");
    }
}
