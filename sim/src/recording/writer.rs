//! The MCAP writer: a thread of its own fed with batches through a bounded
//! channel. A live recording (`Delivery::Lossy`) never waits for it: a
//! batch that finds the channel full is dropped and counted. An offline
//! recording (`Delivery::Blocking`) waits instead and loses nothing.
//!
//! Messages go into uncompressed chunks that are buffered in memory and
//! written whole, each closed after at most `CHUNK_BYTES` or `CHUNK_SECS`
//! and flushed to the file: a killed process leaves a file whose complete
//! chunks an MCAP reader still reads (no summary, no footer).

use super::layout::*;
use anyhow::{anyhow, Context, Result};
use mcap::records::{MessageHeader, Metadata};
use mcap::write::NoSeek;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A chunk is closed when its messages reach this size [bytes]…
pub const CHUNK_BYTES: usize = 1 << 20;
/// …or when it is this old [s].
pub const CHUNK_SECS: f64 = 0.5;
/// Items per batch at most.
const BATCH: usize = 512;
/// Batches in flight at most.
const IN_FLIGHT: usize = 64;
/// A live recording hands over a partial batch once it is this old.
const BATCH_AGE: Duration = Duration::from_millis(20);

/// Whether the producer may wait for the writer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Delivery {
    /// Wait when the writer is behind (offline runs).
    Blocking,
    /// Drop and count instead of waiting (live runs).
    Lossy,
}

/// Which clock gives a message its MCAP `log_time`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LogClock {
    /// The simulated time (offline runs).
    Simulated,
    /// `CLOCK_MONOTONIC` when the sample was written (live runs); the
    /// simulated time goes into `publish_time`.
    Monotonic,
}

/// One thing to record.
// Nearly every item is a state: boxing it would allocate per sample,
// while the batches that hold items are reused.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum Item {
    /// A state sample.
    State(StateRecord),
    /// A client input, received at `log_ns`.
    Input { log_ns: u64, input: InputRecord },
    /// An event (JSON) at `log_ns`, simulated time `time`.
    Event {
        log_ns: u64,
        time: f64,
        json: String,
    },
}

/// What the writer wrote.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Written {
    /// The file.
    pub path: PathBuf,
    /// State messages.
    pub states: u64,
    /// Input messages.
    pub inputs: u64,
    /// Event messages.
    pub events: u64,
    /// State samples dropped because the writer was behind.
    pub dropped: u64,
    /// Chunks written.
    pub chunks: u64,
    /// File size [bytes].
    pub bytes: u64,
}

/// A recording being written.
pub struct McapRecorder {
    path: PathBuf,
    delivery: Delivery,
    batch: Vec<Item>,
    batch_since: Instant,
    to_writer: Option<SyncSender<Vec<Item>>>,
    spare: Receiver<Vec<Item>>,
    writer: Option<JoinHandle<Result<Written>>>,
    dropped: u64,
}

/// Simulated time [s] to MCAP nanoseconds.
fn sim_ns(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 {
        (t * 1e9).round() as u64
    } else {
        0
    }
}

struct Channels {
    state: u16,
    input: u16,
    event: u16,
}

fn open(
    path: &Path,
    metadata: &BTreeMap<String, String>,
) -> Result<(mcap::Writer<NoSeek<BufWriter<File>>>, Channels)> {
    let file = File::create(path).with_context(|| format!("cannot write {}", path.display()))?;
    let options = mcap::WriteOptions::new()
        .compression(None)
        .chunk_size(None)
        .disable_seeking(true)
        .profile("")
        .library(format!("halfcar {}", env!("CARGO_PKG_VERSION")));
    let mut w = options
        .create(NoSeek::new(BufWriter::with_capacity(1 << 16, file)))
        .map_err(|e| anyhow!("cannot start {}: {e}", path.display()))?;
    let e = |e: mcap::McapError| anyhow!("cannot write {}: {e}", path.display());
    let mut state_meta = BTreeMap::new();
    state_meta.insert("struct".to_string(), state_struct());
    state_meta.insert("fields".to_string(), state_fields().join(","));
    state_meta.insert("units".to_string(), state_units().join(","));
    let mut input_meta = BTreeMap::new();
    input_meta.insert("struct".to_string(), input_struct());
    input_meta.insert("fields".to_string(), INPUT_FIELDS.map(|f| f.0).join(","));
    input_meta.insert("units".to_string(), INPUT_FIELDS.map(|f| f.1).join(","));
    let s = w
        .add_schema(STATE_SCHEMA, "omgidl", state_idl().as_bytes())
        .map_err(e)?;
    let state = w
        .add_channel(s, STATE_TOPIC, "cdr", &state_meta)
        .map_err(e)?;
    let s = w
        .add_schema(INPUT_SCHEMA, "omgidl", input_idl().as_bytes())
        .map_err(e)?;
    let input = w
        .add_channel(s, INPUT_TOPIC, "cdr", &input_meta)
        .map_err(e)?;
    let s = w
        .add_schema(EVENT_SCHEMA, "jsonschema", EVENT_JSON_SCHEMA.as_bytes())
        .map_err(e)?;
    let event = w
        .add_channel(s, EVENT_TOPIC, "json", &BTreeMap::new())
        .map_err(e)?;
    w.write_metadata(&Metadata {
        name: METADATA_NAME.into(),
        metadata: metadata.clone(),
    })
    .map_err(e)?;
    // Header, schemas, channels and the metadata on disk before any sample.
    w.flush().map_err(e)?;
    Ok((
        w,
        Channels {
            state,
            input,
            event,
        },
    ))
}

fn write_all(
    path: PathBuf,
    mut w: mcap::Writer<NoSeek<BufWriter<File>>>,
    ch: Channels,
    clock: LogClock,
    items: Receiver<Vec<Item>>,
    give_back: SyncSender<Vec<Item>>,
) -> Result<Written> {
    let shown = path.display().to_string();
    let e = |e: mcap::McapError| anyhow!("cannot write {shown}: {e}");
    let mut out = Written {
        path: path.clone(),
        ..Written::default()
    };
    let mut state_buf = [0u8; STATE_BYTES];
    let mut input_buf = [0u8; INPUT_BYTES];
    let (mut in_chunk, mut chunk_start) = (0usize, Instant::now());
    let mut seq = [0u32; 3];
    let limit = Duration::from_secs_f64(CHUNK_SECS);
    loop {
        let batch = match items.recv_timeout(limit) {
            Ok(b) => Some(b),
            Err(RecvTimeoutError::Timeout) => None,
            Err(RecvTimeoutError::Disconnected) => break,
        };
        if let Some(mut batch) = batch {
            for item in batch.drain(..) {
                let (header, data): (MessageHeader, &[u8]) = match &item {
                    Item::State(r) => {
                        r.encode(&mut state_buf);
                        let (log, publish) = match clock {
                            LogClock::Simulated => (sim_ns(r.time()), sim_ns(r.time())),
                            LogClock::Monotonic => (r.monotonic_ns, sim_ns(r.time())),
                        };
                        seq[0] = seq[0].wrapping_add(1);
                        out.states += 1;
                        (
                            MessageHeader {
                                channel_id: ch.state,
                                sequence: seq[0],
                                log_time: log,
                                publish_time: publish,
                            },
                            &state_buf,
                        )
                    }
                    Item::Input { log_ns, input } => {
                        input.encode(&mut input_buf);
                        seq[1] = seq[1].wrapping_add(1);
                        out.inputs += 1;
                        (
                            MessageHeader {
                                channel_id: ch.input,
                                sequence: seq[1],
                                log_time: *log_ns,
                                publish_time: *log_ns,
                            },
                            &input_buf,
                        )
                    }
                    Item::Event { log_ns, time, json } => {
                        seq[2] = seq[2].wrapping_add(1);
                        out.events += 1;
                        let log = match clock {
                            LogClock::Simulated => sim_ns(*time),
                            LogClock::Monotonic => *log_ns,
                        };
                        (
                            MessageHeader {
                                channel_id: ch.event,
                                sequence: seq[2],
                                log_time: log,
                                publish_time: sim_ns(*time),
                            },
                            json.as_bytes(),
                        )
                    }
                };
                if in_chunk == 0 {
                    chunk_start = Instant::now();
                }
                w.write_to_known_channel(&header, data).map_err(e)?;
                in_chunk += data.len() + 31;
                if in_chunk >= CHUNK_BYTES {
                    w.flush().map_err(e)?;
                    out.chunks += 1;
                    in_chunk = 0;
                }
            }
            let _ = give_back.try_send(batch);
        }
        if in_chunk > 0 && chunk_start.elapsed() >= limit {
            w.flush().map_err(e)?;
            out.chunks += 1;
            in_chunk = 0;
        }
    }
    if in_chunk > 0 {
        out.chunks += 1;
    }
    w.finish().map_err(e)?;
    let mut file = w.into_inner().into_inner();
    file.flush()
        .with_context(|| format!("cannot write {shown}"))?;
    let file = file
        .into_inner()
        .map_err(|e| anyhow!("cannot write {shown}: {}", e.error()))?;
    file.sync_data()
        .with_context(|| format!("cannot write {shown}"))?;
    out.bytes = file.metadata().map(|m| m.len()).unwrap_or(0);
    Ok(out)
}

impl McapRecorder {
    /// Start a recording at `path` with the run's `metadata` (written at once).
    pub fn create(
        path: &Path,
        metadata: &BTreeMap<String, String>,
        clock: LogClock,
        delivery: Delivery,
    ) -> Result<McapRecorder> {
        let (w, channels) = open(path, metadata)?;
        let (to_writer, items) = sync_channel::<Vec<Item>>(IN_FLIGHT);
        let (give_back, spare) = sync_channel(IN_FLIGHT + 1);
        let p = path.to_path_buf();
        let writer = std::thread::Builder::new()
            .name("halfcar-mcap".into())
            .spawn(move || write_all(p, w, channels, clock, items, give_back))
            .context("cannot start the MCAP writer thread")?;
        Ok(McapRecorder {
            path: path.to_path_buf(),
            delivery,
            batch: Vec::with_capacity(BATCH),
            batch_since: Instant::now(),
            to_writer: Some(to_writer),
            spare,
            writer: Some(writer),
            dropped: 0,
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// State samples dropped so far.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Record one item.
    pub fn push(&mut self, item: Item) -> Result<()> {
        if self.batch.is_empty() {
            self.batch_since = Instant::now();
        }
        self.batch.push(item);
        if self.batch.len() >= BATCH {
            self.send()?;
        }
        Ok(())
    }

    /// Hand a partial batch to the writer if it waited long enough (a live
    /// recording calls this regularly, so the file follows the run).
    pub fn tick(&mut self) -> Result<()> {
        if !self.batch.is_empty() && self.batch_since.elapsed() >= BATCH_AGE {
            self.send()?;
        }
        Ok(())
    }

    fn send(&mut self) -> Result<()> {
        let next = self
            .spare
            .try_recv()
            .unwrap_or_else(|_| Vec::with_capacity(BATCH));
        let full = std::mem::replace(&mut self.batch, next);
        let Some(tx) = self.to_writer.as_ref() else {
            return Err(anyhow!("the MCAP writer stopped"));
        };
        let stopped = match self.delivery {
            Delivery::Blocking => tx.send(full).is_err(),
            Delivery::Lossy => match tx.try_send(full) {
                Ok(()) => false,
                Err(TrySendError::Full(lost)) => {
                    self.dropped +=
                        lost.iter().filter(|i| matches!(i, Item::State(_))).count() as u64;
                    false
                }
                Err(TrySendError::Disconnected(_)) => true,
            },
        };
        if stopped {
            // The writer stopped: its error says why.
            return Err(self
                .join()
                .err()
                .unwrap_or_else(|| anyhow!("the MCAP writer stopped")));
        }
        Ok(())
    }

    fn join(&mut self) -> Result<Written> {
        self.to_writer = None;
        match self.writer.take() {
            Some(w) => w
                .join()
                .map_err(|_| anyhow!("the MCAP writer thread panicked"))?,
            None => Err(anyhow!("the MCAP writer already stopped")),
        }
    }

    /// Write what is left, the summary and the footer; wait for the writer.
    pub fn finish(mut self) -> Result<Written> {
        if !self.batch.is_empty() {
            // The last batch waits whatever the delivery: the run is over.
            let full = std::mem::take(&mut self.batch);
            if let Some(tx) = self.to_writer.as_ref() {
                let _ = tx.send(full);
            }
        }
        let mut w = self.join()?;
        w.dropped = self.dropped;
        Ok(w)
    }
}

impl Drop for McapRecorder {
    fn drop(&mut self) {
        // Not finished (an error elsewhere): close the file properly anyway,
        // a partial recording is still worth reading.
        if self.writer.is_some() {
            let _ = self.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use halfcar_core::record::ROW_LEN;

    #[test]
    fn a_finished_recording_reads_back_every_message_bit_for_bit() {
        let dir = std::env::temp_dir().join(format!("halfcar-mcap-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("unit.mcap");
        let mut meta = BTreeMap::new();
        meta.insert("dt_s".to_string(), "0.001".to_string());
        let mut rec =
            McapRecorder::create(&path, &meta, LogClock::Simulated, Delivery::Blocking).unwrap();
        let n = 5000u64;
        for i in 1..=n {
            let mut row = [0.0; ROW_LEN];
            row[0] = i as f64 * 1e-3;
            row[5] = (i as f64).sqrt() / 3.0;
            rec.push(Item::State(StateRecord::offline(i, row))).unwrap();
        }
        rec.push(Item::Event {
            log_ns: 0,
            time: 1.0,
            json: "{\"kind\":\"x\"}".into(),
        })
        .unwrap();
        let w = rec.finish().unwrap();
        assert_eq!((w.states, w.events, w.dropped), (n, 1, 0));
        assert!(w.chunks >= 2, "{w:?}");
        let bytes = std::fs::read(&path).unwrap();
        let mut seen = 0u64;
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            if m.channel.topic == STATE_TOPIC {
                let r = StateRecord::decode(&m.data).unwrap();
                seen += 1;
                assert_eq!(r.seq, seen);
                assert_eq!(r.row[5].to_bits(), ((seen as f64).sqrt() / 3.0).to_bits());
                assert_eq!(m.log_time, sim_ns(r.time()));
            }
        }
        assert_eq!(seen, n);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
