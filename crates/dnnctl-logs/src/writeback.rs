//! Early writeback of a log being written: a helper thread has the kernel write the file's
//! data to disk while more is being written (`sync_data` on a second handle of the file,
//! once per [`WRITEBACK_BYTES`] written), so the sync before the rename
//! ([`dnnctl_io::AtomicFile::commit`]) finds little left to write. With the whole file left
//! to it, that sync was 74 ms of `fly --duration 600`'s 0.4 to 0.5 s (29 MB;
//! docs/benchmarks.md).
//!
//! The early syncs only start the work sooner: a failed one is ignored, and the file is
//! synced once more before it is renamed into place, which reports any error. A request
//! while a sync is still running is dropped (the next one covers its bytes).

use std::fs::File;
use std::sync::mpsc::{sync_channel, SyncSender};
use std::thread::JoinHandle;

/// Bytes written between two early syncs.
pub(crate) const WRITEBACK_BYTES: u64 = 4 << 20;

/// The helper thread's end, owned by the file's writer.
pub(crate) struct Writeback {
    to_syncer: Option<SyncSender<()>>,
    handle: Option<JoinHandle<()>>,
    /// The file's length at which the next early sync is asked for.
    next_bytes: u64,
}

impl Writeback {
    /// Starts the helper on a second handle of `file`. Without one (or without a thread),
    /// nothing is synced early and the writer does not notice.
    pub(crate) fn start(file: &File) -> Writeback {
        let helper = file.try_clone().ok().and_then(|handle| {
            let (to_syncer, requests) = sync_channel::<()>(1);
            std::thread::Builder::new()
                .name("mcap writeback".into())
                .spawn(move || {
                    while requests.recv().is_ok() {
                        let _ = handle.sync_data();
                    }
                })
                .ok()
                .map(|thread| (to_syncer, thread))
        });
        let (to_syncer, handle) = helper.unzip();
        Writeback {
            to_syncer,
            handle,
            next_bytes: WRITEBACK_BYTES,
        }
    }

    /// Tells the helper the file is now `written_bytes` long: past the next mark, it syncs.
    pub(crate) fn wrote(&mut self, written_bytes: u64) {
        if written_bytes >= self.next_bytes {
            self.next_bytes = written_bytes + WRITEBACK_BYTES;
            if let Some(to_syncer) = &self.to_syncer {
                let _ = to_syncer.try_send(());
            }
        }
    }
}

impl Drop for Writeback {
    /// Stops the helper, after the sync it may be running.
    fn drop(&mut self) {
        self.to_syncer = None;
        if let Some(handle) = self.handle.take() {
            let _ = handle.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    #[test]
    fn the_helper_syncs_past_each_mark_and_stops_when_dropped() {
        let mut file = tempfile::tempfile().unwrap();
        let mut writeback = Writeback::start(&file);
        assert!(writeback.handle.is_some(), "no helper thread");
        file.write_all(&[7; 1000]).unwrap();
        writeback.wrote(1000);
        assert_eq!(writeback.next_bytes, WRITEBACK_BYTES);
        writeback.wrote(WRITEBACK_BYTES + 5);
        assert_eq!(writeback.next_bytes, 2 * WRITEBACK_BYTES + 5);
        drop(writeback);
        assert_eq!(file.metadata().unwrap().len(), 1000);
    }
}
