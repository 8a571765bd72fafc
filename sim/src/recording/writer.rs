//! The MCAP writer: a `batch::Sink` on a thread of its own. A live
//! recording (`Delivery::Lossy`) never waits for it: a batch that finds the
//! channel full is dropped and its states counted. An offline recording
//! (`Delivery::Blocking`) waits instead and loses nothing.
//!
//! Messages go into uncompressed chunks that are buffered in memory and
//! written whole, each closed after at most `CHUNK_BYTES` or `CHUNK_SECS`
//! and flushed to the file: a killed process leaves a file whose complete
//! chunks an MCAP reader still reads (no summary, no footer).

use super::layout::*;
pub use crate::batch::Delivery;
use crate::batch::{Batched, Sink, Sizes};
use anyhow::{anyhow, Context, Result};
use mcap::records::{MessageHeader, Metadata};
use mcap::write::NoSeek;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// A chunk is closed when its messages reach this size [bytes]…
pub const CHUNK_BYTES: usize = 1 << 20;
/// …or when it is this old [s].
pub const CHUNK_SECS: f64 = 0.5;
/// Items per batch, batches in flight at most (64 × 512 samples: 3.3 s at
/// 10 kHz), and how often the writer looks at the chunk's age.
const SIZES: Sizes = Sizes {
    batch: 512,
    in_flight: 64,
    idle: Duration::from_millis(500),
};
/// A live recording hands over a partial batch once it is this old.
const BATCH_AGE: Duration = Duration::from_millis(20);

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

type McapFile = mcap::Writer<NoSeek<BufWriter<File>>>;

fn open(
    path: &Path,
    metadata: &BTreeMap<String, String>,
    flags: &[FlagBit],
) -> Result<(McapFile, Channels)> {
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
    state_meta.insert("flags".to_string(), flags_json(flags));
    let mut input_meta = BTreeMap::new();
    input_meta.insert("struct".to_string(), input_struct());
    input_meta.insert("fields".to_string(), INPUT_FIELDS.map(|f| f.0).join(","));
    input_meta.insert("units".to_string(), INPUT_FIELDS.map(|f| f.1).join(","));
    let s = w
        .add_schema(STATE_SCHEMA, "omgidl", state_idl(flags).as_bytes())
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
        .add_schema(EVENT_SCHEMA, "jsonschema", event_json_schema().as_bytes())
        .map_err(e)?;
    let event = w
        .add_channel(s, EVENT_TOPIC, "json", &BTreeMap::new())
        .map_err(e)?;
    let mut metadata = metadata.clone();
    metadata.insert("flags".to_string(), flags_json(flags));
    w.write_metadata(&Metadata {
        name: METADATA_NAME.into(),
        metadata,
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

/// The writer thread's side: the file, its channels and the open chunk.
struct McapSink {
    w: McapFile,
    ch: Channels,
    clock: LogClock,
    shown: String,
    out: Written,
    state_buf: [u8; STATE_BYTES],
    input_buf: [u8; INPUT_BYTES],
    /// Bytes in the open chunk and when it was opened.
    in_chunk: usize,
    chunk_start: Instant,
    /// MCAP sequence numbers of state, input and event messages.
    seq: [u32; 3],
}

impl McapSink {
    fn fail(&self, e: mcap::McapError) -> anyhow::Error {
        anyhow!("cannot write {}: {e}", self.shown)
    }

    fn close_chunk(&mut self) -> Result<()> {
        self.w.flush().map_err(|e| self.fail(e))?;
        self.out.chunks += 1;
        self.in_chunk = 0;
        Ok(())
    }

    fn close_old_chunk(&mut self) -> Result<()> {
        if self.in_chunk > 0 && self.chunk_start.elapsed().as_secs_f64() >= CHUNK_SECS {
            self.close_chunk()?;
        }
        Ok(())
    }

    fn write_item(&mut self, item: &Item) -> Result<()> {
        let clock = self.clock;
        let (header, data): (MessageHeader, &[u8]) = match item {
            Item::State(r) => {
                r.encode(&mut self.state_buf);
                let (log, publish) = match clock {
                    LogClock::Simulated => (sim_ns(r.time()), sim_ns(r.time())),
                    LogClock::Monotonic => (r.monotonic_ns(), sim_ns(r.time())),
                };
                self.seq[0] = self.seq[0].wrapping_add(1);
                self.out.states += 1;
                let h = MessageHeader {
                    channel_id: self.ch.state,
                    sequence: self.seq[0],
                    log_time: log,
                    publish_time: publish,
                };
                (h, &self.state_buf)
            }
            Item::Input { log_ns, input } => {
                input.encode(&mut self.input_buf);
                self.seq[1] = self.seq[1].wrapping_add(1);
                self.out.inputs += 1;
                let h = MessageHeader {
                    channel_id: self.ch.input,
                    sequence: self.seq[1],
                    log_time: *log_ns,
                    publish_time: *log_ns,
                };
                (h, &self.input_buf)
            }
            Item::Event { log_ns, time, json } => {
                self.seq[2] = self.seq[2].wrapping_add(1);
                self.out.events += 1;
                let log = match clock {
                    LogClock::Simulated => sim_ns(*time),
                    LogClock::Monotonic => *log_ns,
                };
                let h = MessageHeader {
                    channel_id: self.ch.event,
                    sequence: self.seq[2],
                    log_time: log,
                    publish_time: sim_ns(*time),
                };
                (h, json.as_bytes())
            }
        };
        if self.in_chunk == 0 {
            self.chunk_start = Instant::now();
        }
        let len = data.len();
        let written = self.w.write_to_known_channel(&header, data);
        written.map_err(|e| self.fail(e))?;
        // A message record: opcode, length, header (22 bytes) and data.
        self.in_chunk += len + 31;
        if self.in_chunk >= CHUNK_BYTES {
            self.close_chunk()?;
        }
        Ok(())
    }
}

impl Sink for McapSink {
    type Item = Item;
    type Done = Written;

    fn write(&mut self, batch: &[Item]) -> Result<()> {
        for item in batch {
            self.write_item(item)?;
        }
        self.close_old_chunk()
    }

    fn idle(&mut self) -> Result<()> {
        self.close_old_chunk()
    }

    fn finish(mut self) -> Result<Written> {
        let shown = self.shown.clone();
        if self.in_chunk > 0 {
            self.out.chunks += 1;
        }
        self.w
            .finish()
            .map_err(|e| anyhow!("cannot write {shown}: {e}"))?;
        let mut file = self.w.into_inner().into_inner();
        file.flush()
            .with_context(|| format!("cannot write {shown}"))?;
        let file = file
            .into_inner()
            .map_err(|e| anyhow!("cannot write {shown}: {}", e.error()))?;
        file.sync_data()
            .with_context(|| format!("cannot write {shown}"))?;
        self.out.bytes = file.metadata().map(|m| m.len()).unwrap_or(0);
        Ok(self.out)
    }

    fn counts(item: &Item) -> bool {
        matches!(item, Item::State(_))
    }
}

/// A recording being written.
pub struct McapRecorder {
    path: PathBuf,
    writer: Batched<McapSink>,
}

impl McapRecorder {
    /// Start a recording at `path` with the run's `metadata` and the
    /// meaning of the state's `flags` bits (written at once).
    pub fn create(
        path: &Path,
        metadata: &BTreeMap<String, String>,
        flags: &[FlagBit],
        clock: LogClock,
        delivery: Delivery,
    ) -> Result<McapRecorder> {
        let (w, ch) = open(path, metadata, flags)?;
        let sink = McapSink {
            w,
            ch,
            clock,
            shown: path.display().to_string(),
            out: Written {
                path: path.to_path_buf(),
                ..Written::default()
            },
            state_buf: [0; STATE_BYTES],
            input_buf: [0; INPUT_BYTES],
            in_chunk: 0,
            chunk_start: Instant::now(),
            seq: [0; 3],
        };
        Ok(McapRecorder {
            path: path.to_path_buf(),
            writer: Batched::start("halfcar-mcap", sink, delivery, SIZES)?,
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// State samples dropped so far.
    pub fn dropped(&self) -> u64 {
        self.writer.dropped()
    }

    /// Record one item.
    pub fn push(&mut self, item: Item) -> Result<()> {
        self.writer.push(item)
    }

    /// Hand a partial batch to the writer if it waited long enough (a live
    /// recording calls this regularly, so the file follows the run).
    pub fn tick(&mut self) -> Result<()> {
        self.writer.flush_older_than(BATCH_AGE)
    }

    /// Write what is left, the summary and the footer; wait for the writer.
    /// (Dropped unfinished, after an error elsewhere, the file is closed
    /// properly anyway: a partial recording is still worth reading.)
    pub fn finish(self) -> Result<Written> {
        let dropped = self.writer.dropped();
        let mut w = self.writer.finish()?;
        w.dropped = dropped;
        Ok(w)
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
            McapRecorder::create(&path, &meta, &[], LogClock::Simulated, Delivery::Blocking)
                .unwrap();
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
                assert_eq!(r.seq(), seen);
                assert_eq!(r.row[5].to_bits(), ((seen as f64).sqrt() / 3.0).to_bits());
                assert_eq!(m.log_time, sim_ns(r.time()));
            }
        }
        assert_eq!(seen, n);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
