//! The MCAP writer's own thread: the caller encodes messages into batches (headers and CDR
//! payloads back to back in one buffer), this thread writes them into the `mcap` writer,
//! which compresses its chunks (zstd) as they fill. Compression was a third of `fly`'s
//! cycles; on its own thread it runs beside the encoding (and, in `fly`, beside the
//! simulation), while the file's bytes stay the same: the `mcap` writer sees the same
//! messages in the same order, on one thread, whatever the timing.
//!
//! Batches go round: at most [`BATCHES`] exist, sent through a bounded channel and handed
//! back empty, so after the first few nothing is allocated per message.

use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{channel, sync_channel, Receiver, Sender, SyncSender};
use std::thread::JoinHandle;

use dnnctl_io::AtomicFile;
use mcap::records::MessageHeader;

use crate::LogError;

/// The writer the thread owns.
pub(crate) type McapFileWriter = mcap::Writer<BufWriter<AtomicFile>>;

/// A batch is sent once its payloads pass this many bytes (about one MCAP chunk).
const BATCH_BYTES: usize = 1 << 20;
/// Batches in existence: one filling, one queued, one being written.
const BATCHES: usize = 3;

/// Messages encoded, waiting to be written: each header with the end of its payload in
/// `bytes`.
#[derive(Default)]
pub(crate) struct Batch {
    messages: Vec<(MessageHeader, usize)>,
    bytes: Vec<u8>,
}

impl Batch {
    /// The payload buffer, for an encoder to append one message to (see [`Batch::push`]).
    pub(crate) fn take_bytes(&mut self) -> Vec<u8> {
        std::mem::take(&mut self.bytes)
    }

    /// Records the message whose payload ends `bytes` (the buffer from
    /// [`Batch::take_bytes`], with the payload appended).
    pub(crate) fn push(&mut self, header: MessageHeader, bytes: Vec<u8>) {
        self.bytes = bytes;
        self.messages.push((header, self.bytes.len()));
    }

    fn is_full(&self) -> bool {
        self.bytes.len() >= BATCH_BYTES
    }

    fn clear(&mut self) {
        self.messages.clear();
        self.bytes.clear();
    }
}

enum ToWriter {
    Batch(Batch),
    /// Every message was sent: write the summary and hand the file back.
    Finish,
}

/// The caller's end: the batch being filled and the channels to the thread.
pub(crate) struct WriterThread {
    path: PathBuf,
    pub(crate) batch: Batch,
    to_writer: Option<SyncSender<ToWriter>>,
    recycled: Receiver<Batch>,
    /// Batches made so far (at most [`BATCHES`]).
    made: usize,
    handle: Option<JoinHandle<Result<Option<AtomicFile>, LogError>>>,
}

impl WriterThread {
    /// Moves `writer` (schemas, channels and metadata already written) onto its own thread.
    pub(crate) fn spawn(path: &Path, writer: McapFileWriter) -> Result<Self, LogError> {
        let (to_writer, batches) = sync_channel(1);
        let (give_back, recycled) = channel();
        let thread_path = path.to_path_buf();
        let handle = std::thread::Builder::new()
            .name("mcap writer".into())
            .spawn(move || write_batches(&thread_path, writer, &batches, &give_back))
            .map_err(|e| LogError::io(path, "starting the MCAP writer thread", e))?;
        Ok(WriterThread {
            path: path.to_path_buf(),
            batch: Batch::default(),
            to_writer: Some(to_writer),
            recycled,
            made: 1,
            handle: Some(handle),
        })
    }

    /// Sends the batch to the thread if it is full.
    pub(crate) fn flush_if_full(&mut self) -> Result<(), LogError> {
        if self.batch.is_full() {
            self.send_batch()?;
        }
        Ok(())
    }

    fn send_batch(&mut self) -> Result<(), LogError> {
        let next = match self.recycled.try_recv() {
            Ok(empty) => empty,
            Err(_) if self.made < BATCHES => {
                self.made += 1;
                Batch::default()
            }
            // Every batch is out: wait for one to come back.
            Err(_) => match self.recycled.recv() {
                Ok(empty) => empty,
                Err(_) => return Err(self.thread_error()),
            },
        };
        let full = std::mem::replace(&mut self.batch, next);
        self.send(ToWriter::Batch(full))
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
        let last = std::mem::take(&mut self.batch);
        self.send(ToWriter::Batch(last))?;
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

/// The thread: writes each batch it receives, hands it back empty; on `Finish`, the
/// summary, and the file. Ends with `None` when the caller went away without finishing.
fn write_batches(
    path: &Path,
    mut writer: McapFileWriter,
    batches: &Receiver<ToWriter>,
    give_back: &Sender<Batch>,
) -> Result<Option<AtomicFile>, LogError> {
    while let Ok(what) = batches.recv() {
        match what {
            ToWriter::Batch(mut batch) => {
                write_batch(path, &mut writer, &batch)?;
                batch.clear();
                let _ = give_back.send(batch);
            }
            ToWriter::Finish => return finish_file(path, writer).map(Some),
        }
    }
    Ok(None)
}

fn write_batch(path: &Path, writer: &mut McapFileWriter, batch: &Batch) -> Result<(), LogError> {
    let mut start = 0;
    for &(header, end) in &batch.messages {
        writer
            .write_to_known_channel(&header, &batch.bytes[start..end])
            .map_err(|e| LogError::Mcap {
                path: path.to_path_buf(),
                offset: 0,
                what: format!("writing a message: {e}"),
            })?;
        start = end;
    }
    Ok(())
}

fn finish_file(path: &Path, mut writer: McapFileWriter) -> Result<AtomicFile, LogError> {
    writer.finish().map_err(|e| LogError::Mcap {
        path: path.to_path_buf(),
        offset: 0,
        what: format!("finishing the file: {e}"),
    })?;
    writer
        .into_inner()
        .into_inner()
        .map_err(|e| LogError::io(path, "flushing", e.into_error()))
}
