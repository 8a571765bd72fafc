//! Live recordings (docs/recording.md): samples of a served model written
//! to MCAP off the real-time thread. `LiveRecording` is fed on the thread
//! that drains the loop's lock-free queue (`run --record`, a `SampleSink`)
//! or on a subscriber's thread (`halfcar record`); it hands batches to the
//! writer thread of `halfcar_sim::recording` and drops (and counts) rather
//! than wait when the writer falls behind. Events are derived from
//! consecutive samples; client inputs come from a subscriber of its own.

use crate::ipc::control;
use crate::ipc::payload::*;
use crate::ipc::services::{self, InputSubscriber, IpcNode, Names};
use crate::rt::clock::now_ns;
use crate::server::SignalChange;
use anyhow::Result;
use halfcar_core::record::ROW_LEN;
use halfcar_core::{Input, Outputs, NQ, NS, NU, N_CHANNELS};
use halfcar_sim::recording::layout::{place, Place, HEADER_WORDS};
use halfcar_sim::recording::{
    json_str, Delivery, FlagBit, InputRecord, Item, LogClock, McapRecorder, StateRecord, Written,
};
use std::collections::BTreeMap;
use std::path::Path;

/// Node name of a recorder.
pub const RECORD_NODE: &str = "halfcar-record";

/// What each bit of `StateSample::flags` means, for the recordings' schema
/// and metadata (the bits are the `FLAG_*` constants of `ipc::payload`).
pub const STATE_FLAGS: [FlagBit; 10] = [
    FlagBit {
        mask: FLAG_FAIL_SAFE,
        name: "fail_safe",
        meaning: "the loop is in fail-safe (torques forced to zero)",
    },
    FlagBit {
        mask: FLAG_CLIENT_INPUT,
        name: "client_input",
        meaning: "the input in use came from a client (else from the scenario)",
    },
    FlagBit {
        mask: FLAG_LOCK_STEP,
        name: "lock_step",
        meaning: "lock-step mode (time driven by step requests)",
    },
    FlagBit {
        mask: FLAG_STEP_ERROR,
        name: "step_error",
        meaning: "the last step was refused; the state is the previous one",
    },
    FlagBit {
        mask: FLAG_INPUT_REJECTED,
        name: "input_rejected",
        meaning: "lock-step response: the request's input was rejected, no step taken",
    },
    FlagBit {
        mask: FLAG_REQUEST_REJECTED,
        name: "request_rejected",
        meaning: "lock-step response: the request was refused whole (too many steps or reserved not 0)",
    },
    FlagBit {
        mask: FLAG_STOPPING,
        name: "stopping",
        meaning: "lock-step response: the model is stopping, fewer steps than asked",
    },
    FlagBit {
        mask: FLAG_OVERTURNED,
        name: "overturned",
        meaning: "the car has overturned (frame beyond ±90°) since the start",
    },
    FlagBit {
        mask: FLAG_AIRBORNE,
        name: "airborne",
        meaning: "both tires were off the road for 0.5 s since the start",
    },
    FlagBit {
        mask: FLAG_SIGNAL_ACTIVE,
        name: "signal_active",
        meaning: "an override or fault is active (signals_active not 0): outputs or input may differ from the truth",
    },
];

/// The fields of a sample that its record keeps besides the row and the
/// true outputs, at their places in `layout::STATE_HEADER` (a name not
/// there does not compile; a test checks that these are all its fields).
fn header_fields(s: &mut StateSample) -> [(Place, HeaderField<'_>); 16] {
    use HeaderField::{Narrow, Wide};
    [
        (const { place("seq") }, Wide(&mut s.seq)),
        (const { place("monotonic_ns") }, Wide(&mut s.monotonic_ns)),
        (const { place("flags") }, Narrow(&mut s.flags)),
        (const { place("reserved") }, Narrow(&mut s.reserved)),
        (const { place("input_seq") }, Wide(&mut s.input_seq)),
        (
            const { place("inputs_accepted") },
            Wide(&mut s.inputs_accepted),
        ),
        (
            const { place("inputs_rejected") },
            Wide(&mut s.inputs_rejected),
        ),
        (
            const { place("fail_safe_entries") },
            Wide(&mut s.fail_safe_entries),
        ),
        (const { place("overruns") }, Wide(&mut s.overruns)),
        (const { place("step_errors") }, Wide(&mut s.step_errors)),
        (const { place("inputs_lost") }, Wide(&mut s.inputs_lost)),
        (
            const { place("inputs_out_of_order") },
            Wide(&mut s.inputs_out_of_order),
        ),
        (
            const { place("requests_served") },
            Wide(&mut s.requests_served),
        ),
        (
            const { place("requests_rejected") },
            Wide(&mut s.requests_rejected),
        ),
        (
            const { place("signals_active") },
            Wide(&mut s.signals_active),
        ),
        (
            const { place("signal_changes") },
            Wide(&mut s.signal_changes),
        ),
    ]
}

/// A `u64` or `u32` field of a sample.
enum HeaderField<'a> {
    Wide(&'a mut u64),
    Narrow(&'a mut u32),
}

// Every byte of a sample is in the header (`header_fields`), the model
// part (step, time, q, q̇, s, input, outputs: the row) or the true
// outputs: a field added to `StateSample` fails here until it is recorded.
const _: () = assert!(
    std::mem::size_of::<StateSample>()
        == 8 * HEADER_WORDS + 8 * (2 + 2 * NQ + NS + NU + 2 * N_CHANNELS)
);

/// The recorded form of a sample: the row as the controller sees it (the
/// faulted outputs, as `run --csv` writes it) and the true outputs.
pub fn state_record(s: &StateSample) -> StateRecord {
    let mut r = StateRecord::offline(s.seq, s.row());
    r.outputs_true = s.outputs_true;
    let mut sample = *s;
    for (place, field) in header_fields(&mut sample) {
        let value = match field {
            HeaderField::Wide(v) => *v,
            HeaderField::Narrow(v) => *v as u64,
        };
        r.set_at(place, value);
    }
    r
}

/// The sample a record was made from (`monotonic_ns` as recorded).
pub fn state_sample(r: &StateRecord) -> StateSample {
    let row: &[f64; ROW_LEN] = &r.row;
    let mut s = StateSample::ZERO;
    for (place, field) in header_fields(&mut s) {
        let value = r.get_at(place);
        match field {
            HeaderField::Wide(v) => *v = value,
            HeaderField::Narrow(v) => *v = value as u32,
        }
    }
    s.outputs_true = r.outputs_true;
    s.outputs.copy_from_slice(&row[..N_CHANNELS]);
    let mut at = N_CHANNELS;
    s.q.copy_from_slice(&row[at..at + NQ]);
    at += NQ;
    s.qd.copy_from_slice(&row[at..at + NQ]);
    at += NQ;
    s.s.copy_from_slice(&row[at..at + NS]);
    at += NS;
    s.input.copy_from_slice(&row[at..at + NU]);
    s.time = s.outputs[Outputs::channel_index("time").unwrap_or(0)];
    s.step = s.outputs[Outputs::channel_index("step").unwrap_or(1)] as u64;
    s
}

/// Events seen between two consecutive samples.
#[derive(Default)]
pub struct EventDetector {
    last: Option<StateSample>,
}

impl EventDetector {
    /// The events `s` shows against the previous sample (or, for the
    /// first, against a model at rest without signals), as JSON of the
    /// recordings' event schema (`layout::event_json_schema`).
    pub fn events(&mut self, s: &StateSample) -> Vec<String> {
        let mut out = Vec::new();
        let ev = |kind: &str, count: u64| {
            format!(
                "{{\"seq\":{},\"time\":{:?},\"kind\":\"{kind}\",\"count\":{count}}}",
                s.seq, s.time
            )
        };
        let first = self.last.is_none();
        let p = self.last.unwrap_or(StateSample::ZERO);
        let on = |f: u32| (p.flags & f != 0, s.flags & f != 0);
        for (flag, entered, left) in [
            (FLAG_FAIL_SAFE, "fail_safe_entered", Some("fail_safe_left")),
            (
                FLAG_CLIENT_INPUT,
                "client_input_started",
                Some("client_input_stopped"),
            ),
            (FLAG_OVERTURNED, "overturned", None),
            (FLAG_AIRBORNE, "airborne", None),
        ] {
            match (on(flag), left) {
                ((false, true), _) => out.push(ev(entered, 1)),
                ((true, false), Some(left)) => out.push(ev(left, 1)),
                _ => {}
            }
        }
        // Counters: what grew since the previous sample (the first sample
        // has no previous one: what it counts happened before recording).
        if !first {
            let more = |a: u64, b: u64| b.saturating_sub(a);
            for (kind, n) in [
                (
                    "inputs_rejected",
                    more(p.inputs_rejected, s.inputs_rejected),
                ),
                ("inputs_lost", more(p.inputs_lost, s.inputs_lost)),
                (
                    "inputs_out_of_order",
                    more(p.inputs_out_of_order, s.inputs_out_of_order),
                ),
                ("overruns", more(p.overruns, s.overruns)),
                ("step_errors", more(p.step_errors, s.step_errors)),
                (
                    "requests_rejected",
                    more(p.requests_rejected, s.requests_rejected),
                ),
                ("samples_missed", more(p.seq + 1, s.seq)),
                ("signals_changed", more(p.signal_changes, s.signal_changes)),
            ] {
                if n > 0 {
                    out.push(ev(kind, n));
                }
            }
        }
        let changed = p.signals_active ^ s.signals_active;
        for bit in (0..64).filter(|b| changed & (1 << b) != 0) {
            let kind = if s.signals_active & (1 << bit) != 0 {
                "signal_on"
            } else {
                "signal_off"
            };
            let mut e = ev(kind, 1);
            e.pop();
            out.push(format!("{e},\"signal\":{bit}}}"));
        }
        self.last = Some(*s);
        out
    }
}

/// The `signal_control` event of a handled control request at sample `seq`.
pub fn control_event(seq: u64, c: &SignalChange) -> String {
    let mut e = format!(
        "{{\"seq\":{seq},\"time\":{:?},\"kind\":\"signal_control\",\"count\":1,\"command\":{},\"accepted\":{}",
        c.time,
        json_str(control::command_name(c.request.command)),
        c.status == 0
    );
    if c.slot != control::NO_SLOT {
        e.push_str(&format!(",\"signal\":{}", c.slot));
    }
    if let Some(why) = control::Reason::from_code(c.status) {
        e.push_str(&format!(",\"reason\":{}", json_str(&why.to_string())));
    }
    if c.signal.target_kind != control::TARGET_NONE {
        e.push_str(&format!(
            ",\"text\":{}",
            json_str(&control::describe(&c.signal))
        ));
    }
    e.push('}');
    e
}

/// Client inputs as the recorder receives them (a subscriber of its own
/// to the input service, on the calling thread).
pub struct InputTap {
    _node: IpcNode,
    sub: InputSubscriber,
}

impl InputTap {
    /// Subscribe to `<prefix>/input` from a node named `node_name`.
    pub fn open(names: &Names, node_name: &str) -> Result<InputTap> {
        let node = services::node(node_name)?;
        let sub = services::input_service(&node, names)?
            .subscriber_builder()
            .create()
            .map_err(|e| anyhow::anyhow!("cannot subscribe to {}: {e:?}", names.input))?;
        Ok(InputTap { _node: node, sub })
    }

    /// Inputs received since the last call, with their receive time.
    fn drain(&self, mut each: impl FnMut(u64, InputRecord)) {
        while let Ok(Some(s)) = self.sub.receive() {
            let i = Input {
                torque: s.torque,
                road_height: s.road_height,
                road_rate: s.road_rate,
            };
            each(
                now_ns(),
                InputRecord {
                    seq: s.seq,
                    values: i.to_array(),
                },
            );
        }
    }
}

/// What a live recording wrote and lost.
#[derive(Clone, Debug, Default)]
pub struct LiveSummary {
    /// What the writer wrote.
    pub written: Written,
    /// Samples the writer's queue had no room for.
    pub dropped: u64,
    /// Gaps in the sample sequence numbers seen by the recorder (samples
    /// that never reached it: the loop's queue or a subscriber buffer
    /// overflowed, or the model published only one sample per period).
    pub missed: u64,
    /// First and last sequence number recorded.
    pub seq_range: Option<(u64, u64)>,
}

/// A recording of a served model.
pub struct LiveRecording {
    recorder: McapRecorder,
    events: EventDetector,
    inputs: Option<InputTap>,
    /// Input service still to subscribe to (at the first tick, when the
    /// model has opened its services).
    pending_inputs: Option<Names>,
    missed: u64,
    range: Option<(u64, u64)>,
}

impl LiveRecording {
    /// Start recording to `path` with the run's `metadata`; with `inputs`,
    /// the client inputs on those services too (subscribed at the first
    /// `tick`; if that fails the recording goes on without them).
    pub fn create(
        path: &Path,
        metadata: &BTreeMap<String, String>,
        inputs: Option<Names>,
    ) -> Result<LiveRecording> {
        Ok(LiveRecording {
            recorder: McapRecorder::create(
                path,
                metadata,
                &STATE_FLAGS,
                LogClock::Monotonic,
                Delivery::Lossy,
            )?,
            events: EventDetector::default(),
            inputs: None,
            pending_inputs: inputs,
            missed: 0,
            range: None,
        })
    }

    /// One sample (bounded work: a copy into the current batch).
    pub fn sample(&mut self, s: &StateSample) -> Result<()> {
        if let Some((first, last)) = self.range {
            self.missed += s.seq.saturating_sub(last + 1);
            self.range = Some((first, s.seq));
        } else {
            self.range = Some((s.seq, s.seq));
        }
        for json in self.events.events(s) {
            self.recorder.push(Item::Event {
                log_ns: s.monotonic_ns,
                time: s.time,
                json,
            })?;
        }
        self.recorder.push(Item::State(state_record(s)))
    }

    /// A control request the model handled (accepted or refused), as a
    /// `signal_control` event at the latest sample recorded.
    pub fn signal_change(&mut self, c: &SignalChange) -> Result<()> {
        self.recorder.push(Item::Event {
            log_ns: now_ns(),
            time: c.time,
            json: control_event(self.range.map_or(0, |r| r.1), c),
        })
    }

    /// Regularly: take the client inputs that came, hand a partial batch over.
    pub fn tick(&mut self) -> Result<()> {
        if let Some(names) = self.pending_inputs.take() {
            match InputTap::open(&names, RECORD_NODE) {
                Ok(tap) => self.inputs = Some(tap),
                Err(e) => eprintln!("halfcar: warning: recording without client inputs: {e:#}"),
            }
        }
        let mut got = Vec::new();
        if let Some(tap) = &self.inputs {
            tap.drain(|log_ns, input| got.push(Item::Input { log_ns, input }));
        }
        for item in got {
            self.recorder.push(item)?;
        }
        self.recorder.tick()
    }

    /// Samples dropped so far (the writer was behind).
    pub fn dropped(&self) -> u64 {
        self.recorder.dropped()
    }

    /// Close the file; what was written and lost.
    pub fn finish(mut self) -> Result<LiveSummary> {
        self.tick()?;
        let (missed, seq_range) = (self.missed, self.range);
        let written = self.recorder.finish()?;
        Ok(LiveSummary {
            dropped: written.dropped,
            written,
            missed,
            seq_range,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_record_gives_back_the_sample_it_was_made_from() {
        let mut s = StateSample::ZERO;
        s.seq = 4;
        s.step = 3;
        s.time = 0.003;
        s.outputs[0] = 0.003;
        s.outputs[1] = 3.0;
        s.q[2] = 0.25;
        s.qd[10] = -1.5;
        s.s[1] = 2.0;
        s.input[5] = 0.125;
        s.flags = FLAG_FAIL_SAFE | FLAG_SIGNAL_ACTIVE;
        s.overruns = 2;
        s.monotonic_ns = 99;
        s.inputs_lost = 3;
        s.inputs_out_of_order = 4;
        s.requests_served = 5;
        s.requests_rejected = 6;
        s.signals_active = 0b101;
        s.signal_changes = 7;
        s.outputs_true[2] = 12.5;
        s.outputs[2] = 13.5;
        assert_eq!(state_sample(&state_record(&s)), s);
    }

    #[test]
    fn each_field_is_recorded_under_its_state_header_name() {
        let mut s = StateSample::ZERO;
        let places: Vec<Place> = header_fields(&mut s).iter().map(|(p, _)| *p).collect();
        let header: Vec<&str> = halfcar_sim::recording::layout::STATE_HEADER
            .iter()
            .map(|f| f.0)
            .collect();
        let in_order: Vec<Place> = header.iter().map(|n| place(n)).collect();
        assert_eq!(places, in_order, "every field once, in STATE_HEADER order");
        // Each field its own value, read back by name from the record.
        (s.seq, s.monotonic_ns, s.flags, s.input_seq) = (1, 2, 3, 4);
        (s.inputs_accepted, s.inputs_rejected, s.fail_safe_entries) = (5, 6, 7);
        (s.overruns, s.step_errors, s.inputs_lost) = (8, 9, 10);
        (
            s.inputs_out_of_order,
            s.requests_served,
            s.requests_rejected,
        ) = (11, 12, 13);
        (s.signals_active, s.signal_changes) = (14, 15);
        let r = state_record(&s);
        let expected = [1, 2, 3, 0, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15];
        for (name, value) in header.iter().zip(expected) {
            assert_eq!(r.get(name), Some(value), "{name}");
        }
    }

    #[test]
    fn every_flag_bit_has_one_distinct_meaning() {
        let mut all = 0u32;
        for f in STATE_FLAGS {
            assert_eq!(f.mask.count_ones(), 1, "{}", f.name);
            assert_eq!(all & f.mask, 0, "{} repeats a bit", f.name);
            all |= f.mask;
        }
        // The bits are 0..=9 without a hole: a new FLAG_* needs a line here.
        assert_eq!(all, (1 << STATE_FLAGS.len()) - 1);
    }

    #[test]
    fn signal_bits_and_new_counters_make_events() {
        let mut d = EventDetector::default();
        let mut s = StateSample::ZERO;
        s.seq = 1;
        s.inputs_lost = 5; // before the recording: no event
        assert!(d.events(&s).is_empty());
        s.seq = 2;
        s.signals_active = 0b110;
        s.signal_changes = 2;
        s.inputs_lost = 6;
        s.flags = FLAG_OVERTURNED;
        let e = d.events(&s);
        assert_eq!(
            e,
            [
                r#"{"seq":2,"time":0.0,"kind":"overturned","count":1}"#,
                r#"{"seq":2,"time":0.0,"kind":"inputs_lost","count":1}"#,
                r#"{"seq":2,"time":0.0,"kind":"signals_changed","count":2}"#,
                r#"{"seq":2,"time":0.0,"kind":"signal_on","count":1,"signal":1}"#,
                r#"{"seq":2,"time":0.0,"kind":"signal_on","count":1,"signal":2}"#,
            ]
        );
        s.seq = 3;
        s.signals_active = 0b010;
        let e = d.events(&s);
        assert_eq!(
            e,
            [r#"{"seq":3,"time":0.0,"kind":"signal_off","count":1,"signal":2}"#]
        );
    }

    #[test]
    fn events_follow_flags_and_counters() {
        let mut d = EventDetector::default();
        let mut s = StateSample::ZERO;
        s.seq = 1;
        assert!(d.events(&s).is_empty());
        s.seq = 3;
        s.flags = FLAG_FAIL_SAFE;
        s.inputs_rejected = 2;
        let e = d.events(&s);
        assert_eq!(e.len(), 3, "{e:?}");
        assert!(e[0].contains("fail_safe_entered"));
        assert!(e[1].contains("\"inputs_rejected\",\"count\":2"));
        assert!(e[2].contains("samples_missed"));
    }
}
