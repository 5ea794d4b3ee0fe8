//! The MCAP writer's own thread: the caller hands over each message's header(s) and sample
//! ([`Sample`], in batches); this thread encodes them (CDR, into whole chunks,
//! [`Chunk`]), compresses each chunk in one call and writes it ([`McapFile`]). Encoding and
//! compression were half of `fly`'s cycles; on their own thread they run beside the
//! simulation, while the file's bytes stay the same: the chunks are cut by their size alone
//! and written in order, on one thread, whatever the timing.
//!
//! Batches go round: at most [`BATCHES`] exist, sent through a bounded channel and handed
//! back empty, so after the first few nothing is allocated per message.

use std::path::{Path, PathBuf};
use std::sync::mpsc::{channel, sync_channel, Receiver, Sender, SyncSender};
use std::thread::JoinHandle;

use dnnctl_io::AtomicFile;
use mcap::records::MessageHeader;

use crate::flight::{ControlStep, PoseSample};
use crate::mcap_chunk::Chunk;
use crate::mcap_file::McapFile;
use crate::mcap_out::encode_sample;
use crate::LogError;

/// A batch is sent once it holds this many samples (about 1 MB of control steps).
const BATCH_SAMPLES: usize = 2048;
/// Batches in existence: one filling, one queued, one being written.
const BATCHES: usize = 3;

/// One sample to encode, with the header of each message it becomes.
// The two sizes differ (88 and 472 bytes): the batches are kept and reused, so the larger
// size costs memory once (2048 samples, 1 MB a batch), not time.
#[allow(clippy::large_enum_variant)]
pub(crate) enum Sample {
    /// `/pose`.
    Pose(MessageHeader, PoseSample),
    /// `/odom`, `/reference`, `/ground_truth`, `/cmd_vel`, in that order.
    Step([MessageHeader; 4], ControlStep),
}

type Batch = Vec<Sample>;

enum ToWriter {
    Batch(Batch),
    /// Every message was sent: write the summary and hand the file back.
    Finish,
}

/// The caller's end: the batch being filled and the channels to the thread.
pub(crate) struct WriterThread {
    path: PathBuf,
    batch: Batch,
    to_writer: Option<SyncSender<ToWriter>>,
    recycled: Receiver<Batch>,
    /// Batches made so far (at most [`BATCHES`]).
    made: usize,
    handle: Option<JoinHandle<Result<Option<AtomicFile>, LogError>>>,
}

impl WriterThread {
    /// Moves `writer` (schemas, channels and metadata already written) onto its own thread.
    pub(crate) fn spawn(path: &Path, writer: McapFile) -> Result<Self, LogError> {
        let (to_writer, batches) = sync_channel(1);
        let (give_back, recycled) = channel();
        let handle = std::thread::Builder::new()
            .name("mcap writer".into())
            .spawn(move || write_batches(writer, &batches, &give_back))
            .map_err(|e| LogError::io(path, "starting the MCAP writer thread", e))?;
        Ok(WriterThread {
            path: path.to_path_buf(),
            batch: Batch::with_capacity(BATCH_SAMPLES),
            to_writer: Some(to_writer),
            recycled,
            made: 1,
            handle: Some(handle),
        })
    }

    /// Adds `sample` to the batch, and sends the batch to the thread once it is full.
    pub(crate) fn push(&mut self, sample: Sample) -> Result<(), LogError> {
        self.batch.push(sample);
        if self.batch.len() >= BATCH_SAMPLES {
            self.send_batch()?;
        }
        Ok(())
    }

    fn send_batch(&mut self) -> Result<(), LogError> {
        let next = match self.recycled.try_recv() {
            Ok(empty) => empty,
            Err(_) if self.made < BATCHES => {
                self.made += 1;
                Batch::with_capacity(BATCH_SAMPLES)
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

/// The thread: encodes each batch it receives into chunks, writes each chunk once it is
/// full, hands the batch back empty; on `Finish`, the last chunk, the summary, and the file.
/// Ends with `None` when the caller went away without finishing.
fn write_batches(
    mut file: McapFile,
    batches: &Receiver<ToWriter>,
    give_back: &Sender<Batch>,
) -> Result<Option<AtomicFile>, LogError> {
    let mut chunk = Chunk::default();
    while let Ok(what) = batches.recv() {
        match what {
            ToWriter::Batch(mut batch) => {
                for sample in &batch {
                    encode_sample(&mut chunk, sample);
                    if chunk.is_full() {
                        file.write_chunk(&chunk)?;
                        chunk.clear();
                    }
                }
                batch.clear();
                let _ = give_back.send(batch);
            }
            ToWriter::Finish => {
                file.write_chunk(&chunk)?;
                return file.finish().map(Some);
            }
        }
    }
    Ok(None)
}
