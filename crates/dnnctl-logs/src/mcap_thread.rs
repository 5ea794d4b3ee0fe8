//! The MCAP writer's own thread: the caller encodes messages into chunks (their records back
//! to back in one buffer, [`Chunk`]), this thread compresses each chunk whole and writes it
//! ([`McapFile`]). Compression was a third of `fly`'s cycles; on its own thread it runs
//! beside the encoding (and, in `fly`, beside the simulation), while the file's bytes stay
//! the same: the chunks are cut by their size alone and written in order, on one thread,
//! whatever the timing.
//!
//! Chunks go round: at most [`CHUNKS`] exist, sent through a bounded channel and handed
//! back empty, so after the first few nothing is allocated per message.

use std::path::{Path, PathBuf};
use std::sync::mpsc::{channel, sync_channel, Receiver, Sender, SyncSender};
use std::thread::JoinHandle;

use dnnctl_io::AtomicFile;

use crate::mcap_chunk::Chunk;
use crate::mcap_file::McapFile;
use crate::LogError;

/// Chunks in existence: one filling, one queued, one being written.
const CHUNKS: usize = 3;

enum ToWriter {
    Chunk(Chunk),
    /// Every message was sent: write the summary and hand the file back.
    Finish,
}

/// The caller's end: the chunk being filled and the channels to the thread.
pub(crate) struct WriterThread {
    path: PathBuf,
    pub(crate) chunk: Chunk,
    to_writer: Option<SyncSender<ToWriter>>,
    recycled: Receiver<Chunk>,
    /// Chunks made so far (at most [`CHUNKS`]).
    made: usize,
    handle: Option<JoinHandle<Result<Option<AtomicFile>, LogError>>>,
}

impl WriterThread {
    /// Moves `writer` (schemas, channels and metadata already written) onto its own thread.
    pub(crate) fn spawn(path: &Path, writer: McapFile) -> Result<Self, LogError> {
        let (to_writer, chunks) = sync_channel(1);
        let (give_back, recycled) = channel();
        let handle = std::thread::Builder::new()
            .name("mcap writer".into())
            .spawn(move || write_chunks(writer, &chunks, &give_back))
            .map_err(|e| LogError::io(path, "starting the MCAP writer thread", e))?;
        Ok(WriterThread {
            path: path.to_path_buf(),
            chunk: Chunk::default(),
            to_writer: Some(to_writer),
            recycled,
            made: 1,
            handle: Some(handle),
        })
    }

    /// Sends the chunk to the thread if it is full.
    pub(crate) fn flush_if_full(&mut self) -> Result<(), LogError> {
        if self.chunk.is_full() {
            self.send_chunk()?;
        }
        Ok(())
    }

    fn send_chunk(&mut self) -> Result<(), LogError> {
        let next = match self.recycled.try_recv() {
            Ok(empty) => empty,
            Err(_) if self.made < CHUNKS => {
                self.made += 1;
                Chunk::default()
            }
            // Every chunk is out: wait for one to come back.
            Err(_) => match self.recycled.recv() {
                Ok(empty) => empty,
                Err(_) => return Err(self.thread_error()),
            },
        };
        let full = std::mem::replace(&mut self.chunk, next);
        self.send(ToWriter::Chunk(full))
    }

    fn send(&mut self, what: ToWriter) -> Result<(), LogError> {
        let sent = self
            .to_writer
            .as_ref()
            .is_some_and(|t| t.send(what).is_ok());
        if sent {
            Ok(())
        } else {
            Err(self.thread_error())
        }
    }

    /// The error that stopped the thread (it only stops early on one).
    fn thread_error(&mut self) -> LogError {
        self.to_writer = None;
        match self.handle.take().map(JoinHandle::join) {
            Some(Ok(Err(e))) => e,
            _ => LogError::InvalidInput {
                path: self.path.clone(),
                what: "the MCAP writer thread stopped without saying why".into(),
            },
        }
    }

    /// Sends what is left, has the thread write the summary, and returns the file (not yet
    /// renamed into place).
    pub(crate) fn finish(mut self) -> Result<AtomicFile, LogError> {
        let last = std::mem::take(&mut self.chunk);
        self.send(ToWriter::Chunk(last))?;
        self.send(ToWriter::Finish)?;
        self.to_writer = None;
        match self.handle.take().map(JoinHandle::join) {
            Some(Ok(Ok(Some(file)))) => Ok(file),
            Some(Ok(Err(e))) => Err(e),
            _ => Err(LogError::InvalidInput {
                path: self.path.clone(),
                what: "the MCAP writer thread ended without the file".into(),
            }),
        }
    }
}

impl Drop for WriterThread {
    /// Dropped without [`WriterThread::finish`] (an error on the way): the channel closes,
    /// the thread stops without writing a summary, and the temporary file is removed.
    fn drop(&mut self) {
        self.to_writer = None;
        if let Some(handle) = self.handle.take() {
            let _ = handle.join();
        }
    }
}

/// The thread: writes each chunk it receives, hands it back empty; on `Finish`, the
/// summary, and the file. Ends with `None` when the caller went away without finishing.
fn write_chunks(
    mut file: McapFile,
    chunks: &Receiver<ToWriter>,
    give_back: &Sender<Chunk>,
) -> Result<Option<AtomicFile>, LogError> {
    while let Ok(what) = chunks.recv() {
        match what {
            ToWriter::Chunk(mut chunk) => {
                file.write_chunk(&chunk)?;
                chunk.clear();
                let _ = give_back.send(chunk);
            }
            ToWriter::Finish => return file.finish().map(Some),
        }
    }
    Ok(None)
}
