//! The messages of a recording, byte for byte (docs/recording.md).
//!
//! `/halfcar/state` and `/halfcar/input` are little-endian plain CDR
//! (`cdr` message encoding, an `omgidl` schema), so Foxglove decodes them
//! and a reader without any IDL tooling unpacks them with one fixed format
//! (Python: `struct.unpack_from(channel.metadata["struct"], data)`): four
//! bytes of encapsulation header, then naturally aligned `u64`/`u32`/`f64`
//! fields. Every `f64` is stored as its bits, so a recording holds exactly
//! the numbers of the CSV of the same run. `/halfcar/event` is JSON.

use halfcar_core::record::{COLUMNS, ROW_LEN};
use halfcar_core::{Outputs, N_CHANNELS};

/// Topic of the published state (one message per recorded sample).
pub const STATE_TOPIC: &str = "/halfcar/state";
/// Topic of the inputs clients sent (as the recorder received them).
pub const INPUT_TOPIC: &str = "/halfcar/input";
/// Topic of the events (fail-safe entered or left, rejected inputs, …).
pub const EVENT_TOPIC: &str = "/halfcar/event";
/// Name of the metadata record that describes the run.
pub const METADATA_NAME: &str = "halfcar";
/// Schema (root type) names.
pub const STATE_SCHEMA: &str = "halfcar::State";
/// Schema of `/halfcar/input`.
pub const INPUT_SCHEMA: &str = "halfcar::Input";
/// Schema of `/halfcar/event`.
pub const EVENT_SCHEMA: &str = "halfcar::Event";

/// Plain CDR, little endian (XCDR1 `CDR_LE`): the encapsulation header.
pub const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// The fields of a state message before the record row: name, IDL type,
/// unit and what it is (the counters of `halfcar_hil::ipc::payload::StateSample`).
pub const STATE_HEADER: [(&str, &str, &str, &str); 16] = [
    (
        "seq",
        "uint64",
        "1",
        "published samples since the model started (1, 2, ...)",
    ),
    (
        "monotonic_ns",
        "uint64",
        "ns",
        "CLOCK_MONOTONIC when the model wrote the sample (0 offline)",
    ),
    (
        "flags",
        "uint32",
        "1",
        "bit set, the meaning of each bit in the flags list",
    ),
    ("reserved", "uint32", "1", "0"),
    (
        "input_seq",
        "uint64",
        "1",
        "sequence number of the client input in use (0: none)",
    ),
    (
        "inputs_accepted",
        "uint64",
        "1",
        "client inputs accepted so far",
    ),
    (
        "inputs_rejected",
        "uint64",
        "1",
        "client inputs rejected (non-finite or out of range) so far",
    ),
    (
        "fail_safe_entries",
        "uint64",
        "1",
        "times the loop entered fail-safe",
    ),
    ("overruns", "uint64", "1", "loop overruns so far"),
    ("step_errors", "uint64", "1", "refused model steps so far"),
    (
        "inputs_lost",
        "uint64",
        "1",
        "client inputs that never reached the model (gaps in their seq) so far",
    ),
    (
        "inputs_out_of_order",
        "uint64",
        "1",
        "client inputs refused for their seq (0, or not above the last) so far",
    ),
    (
        "requests_served",
        "uint64",
        "1",
        "lock-step requests answered so far",
    ),
    (
        "requests_rejected",
        "uint64",
        "1",
        "lock-step requests refused whole so far",
    ),
    (
        "signals_active",
        "uint64",
        "1",
        "overrides and faults active in this sample: bit i for the signal in slot i (0: none)",
    ),
    (
        "signal_changes",
        "uint64",
        "1",
        "changes of the signals accepted by the model so far (add, remove, clear, switch)",
    ),
];

/// Bytes of an IDL type of `STATE_HEADER` (`uint64`, `uint32`).
const fn idl_bytes(ty: &str) -> usize {
    match ty.as_bytes() {
        b"uint64" => 8,
        b"uint32" => 4,
        _ => panic!("STATE_HEADER: a type other than uint64 or uint32"),
    }
}

/// Bytes of the fields before the row, from `STATE_HEADER`.
const HEADER_BYTES: usize = {
    let mut bytes = 0;
    let mut i = 0;
    while i < STATE_HEADER.len() {
        bytes += idl_bytes(STATE_HEADER[i].1);
        i += 1;
    }
    assert!(bytes % 8 == 0, "STATE_HEADER: u32 fields come in pairs");
    bytes
};

/// 64-bit words before the row (`flags` and `reserved` share one).
pub const HEADER_WORDS: usize = HEADER_BYTES / 8;

/// Where a field of `STATE_HEADER` lies in the header words.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Place {
    /// The word (0: `seq`).
    pub word: usize,
    /// The bit it starts at (32: the high half of a word).
    pub bit: u32,
    /// A `uint64` (else a `uint32`).
    pub wide: bool,
}

/// Where the field `name` of `STATE_HEADER` lies (`None`: no such field).
pub const fn header_place(name: &str) -> Option<Place> {
    let mut offset = 0;
    let mut i = 0;
    while i < STATE_HEADER.len() {
        let bytes = idl_bytes(STATE_HEADER[i].1);
        if same(STATE_HEADER[i].0.as_bytes(), name.as_bytes()) {
            return Some(Place {
                word: offset / 8,
                bit: 8 * (offset % 8) as u32,
                wide: bytes == 8,
            });
        }
        offset += bytes;
        i += 1;
    }
    None
}

/// Where the field `name` lies; for constants (`const { place("seq") }`):
/// a name not in `STATE_HEADER` does not compile.
pub const fn place(name: &str) -> Place {
    match header_place(name) {
        Some(p) => p,
        None => panic!("not a field of STATE_HEADER"),
    }
}

/// `a == b`, in a `const fn`.
const fn same(a: &[u8], b: &[u8]) -> bool {
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

/// Bytes of one state message: header, counters, the record row (the
/// outputs as the controller sees them) and the true outputs.
pub const STATE_BYTES: usize = CDR_LE.len() + HEADER_BYTES + 8 * ROW_LEN + 8 * N_CHANNELS;

/// Prefix of the true outputs' field names (`true_speed`, …).
pub const TRUE_PREFIX: &str = "true_";

/// One bit of a state's `flags`: its mask, a name and what it means. The
/// model's table is `halfcar_hil::recording::STATE_FLAGS`; the writer puts
/// it into the schema and the channel's metadata.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FlagBit {
    pub mask: u32,
    pub name: &'static str,
    pub meaning: &'static str,
}

/// The flag bits as JSON: `[{"bit": 0, "mask": 1, "name": …, "meaning": …}, …]`.
pub fn flags_json(flags: &[FlagBit]) -> String {
    let body: Vec<String> = flags
        .iter()
        .map(|f| {
            format!(
                "{{\"bit\":{},\"mask\":{},\"name\":{},\"meaning\":{}}}",
                f.mask.trailing_zeros(),
                f.mask,
                super::json_str(f.name),
                super::json_str(f.meaning)
            )
        })
        .collect();
    format!("[{}]", body.join(","))
}

/// Bytes of one input message.
pub const INPUT_BYTES: usize = CDR_LE.len() + 8 + 6 * 8;

/// The fields of an input message: name, unit.
pub const INPUT_FIELDS: [(&str, &str); 7] = [
    ("seq", "1"),
    ("T_F", "N*m"),
    ("T_R", "N*m"),
    ("eta_F", "m"),
    ("eta_R", "m"),
    ("eta_dot_F", "m/s"),
    ("eta_dot_R", "m/s"),
];

/// One recorded state: the sample's counters (`STATE_HEADER`), the record
/// row (`halfcar_core::record::COLUMNS` order: channels as the controller
/// sees them, q, q̇, s, u) and the true channels (`Outputs::CHANNELS`
/// order; equal to the row's where no override or fault acts).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateRecord {
    /// The fields of `STATE_HEADER` as the message's words (`header_place`).
    pub header: [u64; HEADER_WORDS],
    pub row: [f64; ROW_LEN],
    pub outputs_true: [f64; N_CHANNELS],
}

impl StateRecord {
    /// A record of `row` alone (an offline run without signals: no
    /// counters, no clock, the true channels those of the row).
    pub fn offline(seq: u64, row: [f64; ROW_LEN]) -> StateRecord {
        let mut r = StateRecord {
            header: [0; HEADER_WORDS],
            row,
            outputs_true: [0.0; N_CHANNELS],
        };
        r.outputs_true.copy_from_slice(&row[..N_CHANNELS]);
        r.set_at(const { place("seq") }, seq);
        r
    }

    /// The header field at `p`.
    pub fn get_at(&self, p: Place) -> u64 {
        let value = self.header[p.word] >> p.bit;
        if p.wide {
            value
        } else {
            value & 0xffff_ffff
        }
    }

    /// Set the header field at `p` (a `uint32` takes the low 32 bits of `value`).
    pub fn set_at(&mut self, p: Place, value: u64) {
        if p.wide {
            self.header[p.word] = value;
        } else {
            let mask = 0xffff_ffffu64 << p.bit;
            self.header[p.word] = (self.header[p.word] & !mask) | ((value & 0xffff_ffff) << p.bit);
        }
    }

    /// The header field `name` (`None`: not in `STATE_HEADER`).
    pub fn get(&self, name: &str) -> Option<u64> {
        header_place(name).map(|p| self.get_at(p))
    }

    /// Set the header field `name`; panics for a name not in `STATE_HEADER`.
    pub fn set(&mut self, name: &str, value: u64) {
        self.set_at(place(name), value);
    }

    /// Published samples since the model started (the `seq` field).
    pub fn seq(&self) -> u64 {
        self.get_at(const { place("seq") })
    }

    /// `CLOCK_MONOTONIC` when the model wrote the sample [ns] (0 offline).
    pub fn monotonic_ns(&self) -> u64 {
        self.get_at(const { place("monotonic_ns") })
    }

    /// Simulated time [s] (the `time` column).
    pub fn time(&self) -> f64 {
        self.row[0]
    }

    /// The message bytes.
    pub fn encode(&self, out: &mut [u8; STATE_BYTES]) {
        out[..4].copy_from_slice(&CDR_LE);
        for (i, w) in self.header.iter().enumerate() {
            out[4 + 8 * i..12 + 8 * i].copy_from_slice(&w.to_le_bytes());
        }
        let base = CDR_LE.len() + HEADER_BYTES;
        for (i, v) in self.row.iter().chain(&self.outputs_true).enumerate() {
            out[base + 8 * i..base + 8 * i + 8].copy_from_slice(&v.to_le_bytes());
        }
    }

    /// From message bytes; `None` if they are not a state message.
    pub fn decode(data: &[u8]) -> Option<StateRecord> {
        if data.len() != STATE_BYTES || data[..4] != CDR_LE {
            return None;
        }
        let word = |i: usize| u64::from_le_bytes(data[4 + 8 * i..12 + 8 * i].try_into().unwrap());
        let base = CDR_LE.len() + HEADER_BYTES;
        let float =
            |i: usize| f64::from_le_bytes(data[base + 8 * i..base + 8 * i + 8].try_into().unwrap());
        Some(StateRecord {
            header: std::array::from_fn(word),
            row: std::array::from_fn(float),
            outputs_true: std::array::from_fn(|i| float(ROW_LEN + i)),
        })
    }
}

/// One client input as received: its sequence number and the six inputs
/// (`T_F, T_R, eta_F, eta_R, η̇_F, η̇_R`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputRecord {
    pub seq: u64,
    pub values: [f64; 6],
}

impl InputRecord {
    /// The message bytes.
    pub fn encode(&self, out: &mut [u8; INPUT_BYTES]) {
        out[..4].copy_from_slice(&CDR_LE);
        out[4..12].copy_from_slice(&self.seq.to_le_bytes());
        for (i, v) in self.values.iter().enumerate() {
            out[12 + 8 * i..20 + 8 * i].copy_from_slice(&v.to_le_bytes());
        }
    }

    /// From message bytes.
    pub fn decode(data: &[u8]) -> Option<InputRecord> {
        if data.len() != INPUT_BYTES || data[..4] != CDR_LE {
            return None;
        }
        let mut values = [0.0; 6];
        for (i, v) in values.iter_mut().enumerate() {
            *v = f64::from_le_bytes(data[12 + 8 * i..20 + 8 * i].try_into().unwrap());
        }
        Some(InputRecord {
            seq: u64::from_le_bytes(data[4..12].try_into().unwrap()),
            values,
        })
    }
}

/// A record column's name as an IDL (and Python) identifier:
/// `q.theta_f` → `q_theta_f`.
pub fn field_name(full: &str) -> String {
    full.replace('.', "_")
}

/// Full names of the record columns (`q.theta_f`, …).
pub fn column_names() -> Vec<String> {
    COLUMNS
        .iter()
        .map(|c| format!("{}{}", c.group.prefix(), c.name))
        .collect()
}

/// Python `struct` format of a state message (the CDR header skipped):
/// the letters of `STATE_HEADER`'s types, runs of more than two counted.
pub fn state_struct() -> String {
    let letters: Vec<char> = STATE_HEADER
        .iter()
        .map(|f| if idl_bytes(f.1) == 8 { 'Q' } else { 'I' })
        .collect();
    let mut format = String::from("<4x");
    for run in letters.chunk_by(|a, b| a == b) {
        match run.len() {
            1 | 2 => format.extend(run),
            n => format.push_str(&format!("{n}{}", run[0])),
        }
    }
    format + &format!("{}d", ROW_LEN + N_CHANNELS)
}

/// Python `struct` format of an input message.
pub fn input_struct() -> String {
    "<4xQ6d".to_string()
}

/// Field names of a state message, in `state_struct` order.
pub fn state_fields() -> Vec<String> {
    STATE_HEADER
        .iter()
        .map(|f| f.0.to_string())
        .chain(column_names().iter().map(|n| field_name(n)))
        .chain(
            Outputs::CHANNELS
                .iter()
                .map(|c| format!("{TRUE_PREFIX}{}", c.name)),
        )
        .collect()
}

/// Units of the fields of a state message, in `state_fields` order.
pub fn state_units() -> Vec<&'static str> {
    STATE_HEADER
        .iter()
        .map(|f| f.2)
        .chain(COLUMNS.iter().map(|c| c.unit))
        .chain(Outputs::CHANNELS.iter().map(|c| c.unit))
        .collect()
}

/// The OMG IDL of a state message; units and meanings in comments, the
/// meaning of each bit of `flags` at the top.
pub fn state_idl(flags: &[FlagBit]) -> String {
    let mut s = String::from(
        "// One recorded sample of halfcar (docs/recording.md). Plain CDR, little endian.\n\
         // Channels are as the controller sees them (after overrides and faults);\n\
         // true_* are the same channels as the plant computed them.\n\
         // Bits of `flags`:\n",
    );
    for f in flags {
        s.push_str(&format!(
            "//   bit {} ({}) {}: {}\n",
            f.mask.trailing_zeros(),
            f.mask,
            f.name,
            f.meaning
        ));
    }
    s.push_str("module halfcar {\n  struct State {\n");
    for (name, ty, unit, what) in STATE_HEADER {
        s.push_str(&format!("    {ty} {name}; // [{unit}] {what}\n"));
    }
    for (c, full) in COLUMNS.iter().zip(column_names()) {
        s.push_str(&format!(
            "    double {}; // [{}] {full}\n",
            field_name(&full),
            c.unit
        ));
    }
    for c in Outputs::CHANNELS.iter() {
        s.push_str(&format!(
            "    double {TRUE_PREFIX}{}; // [{}] {} as the plant computed it\n",
            c.name, c.unit, c.name
        ));
    }
    s.push_str("  };\n};\n");
    s
}

/// The OMG IDL of an input message.
pub fn input_idl() -> String {
    let mut s = String::from(
        "// A client input as received by the recorder. Plain CDR, little endian.\n\
         module halfcar {\n  struct Input {\n",
    );
    for (i, (name, unit)) in INPUT_FIELDS.iter().enumerate() {
        let ty = if i == 0 { "uint64" } else { "double" };
        s.push_str(&format!("    {ty} {name}; // [{unit}]\n"));
    }
    s.push_str("  };\n};\n");
    s
}

/// The kinds of event, what each means and what `count` counts.
pub const EVENT_KINDS: [(&str, &str); 17] = [
    (
        "fail_safe_entered",
        "the loop entered fail-safe (torques forced to zero)",
    ),
    ("fail_safe_left", "the loop left fail-safe"),
    (
        "client_input_started",
        "the input in use came from a client again",
    ),
    (
        "client_input_stopped",
        "the input in use is the scenario's again",
    ),
    ("overturned", "the car overturned (frame beyond ±90°)"),
    ("airborne", "both tires were off the road for 0.5 s"),
    (
        "inputs_rejected",
        "count: client inputs rejected since the last such event",
    ),
    (
        "inputs_lost",
        "count: client inputs that never reached the model",
    ),
    (
        "inputs_out_of_order",
        "count: client inputs refused for their seq",
    ),
    ("overruns", "count: loop overruns"),
    ("step_errors", "count: refused model steps"),
    (
        "requests_rejected",
        "count: lock-step requests refused whole",
    ),
    (
        "samples_missed",
        "count: samples that never reached the recorder (seq gaps)",
    ),
    (
        "signal_on",
        "the override or fault in slot `signal` became active",
    ),
    (
        "signal_off",
        "the override or fault in slot `signal` stopped acting",
    ),
    (
        "signals_changed",
        "count: changes of the signal bench accepted by the model",
    ),
    (
        "signal_control",
        "a control request the model handled (run --record): command, accepted, reason, signal slot, text",
    ),
];

/// The JSON Schema of an event message.
pub fn event_json_schema() -> String {
    let kinds: Vec<String> = EVENT_KINDS
        .iter()
        .map(|(k, _)| super::json_str(k))
        .collect();
    let meanings: Vec<String> = EVENT_KINDS
        .iter()
        .map(|(k, m)| format!("{k}: {m}"))
        .collect();
    format!(
        r#"{{
  "title": "halfcar::Event",
  "description": "Something that happened in the run, derived from consecutive samples",
  "type": "object",
  "properties": {{
    "seq": {{"type": "integer", "description": "sample at which it was seen"}},
    "time": {{"type": "number", "description": "simulated time [s]"}},
    "kind": {{"type": "string", "enum": [{}], "description": {}}},
    "count": {{"type": "integer", "description": "how many since the last event of this kind (1 for a change of state)"}},
    "signal": {{"type": "integer", "description": "slot of the signal (its bit in signals_active), for signal_on, signal_off and signal_control"}},
    "command": {{"type": "string", "description": "signal_control: add, remove, clear, switch, list"}},
    "accepted": {{"type": "boolean", "description": "signal_control: the model made the change"}},
    "reason": {{"type": "string", "description": "signal_control: why it was refused"}},
    "text": {{"type": "string", "description": "signal_control: the signal in words"}}
  }},
  "required": ["seq", "time", "kind", "count"]
}}"#,
        kinds.join(", "),
        super::json_str(&meanings.join("; "))
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn state_messages_round_trip_and_match_the_struct_format() {
        let mut row = [0.0; ROW_LEN];
        for (i, v) in row.iter_mut().enumerate() {
            *v = (i as f64 + 0.1).powi(3) / 7.0;
        }
        row[3] = f64::MIN_POSITIVE / 3.0;
        let mut r = StateRecord {
            header: [0; HEADER_WORDS],
            row,
            outputs_true: std::array::from_fn(|i| -(i as f64) - 0.5),
        };
        // Each field a value of its own, by name.
        for (i, (name, _, _, _)) in STATE_HEADER.iter().enumerate() {
            r.set(name, 7 + i as u64);
        }
        r.set("monotonic_ns", u64::MAX - 1);
        r.set("signals_active", 1 << 63 | 5);
        for (i, (name, _, _, _)) in STATE_HEADER.iter().enumerate() {
            let expected = match *name {
                "monotonic_ns" => u64::MAX - 1,
                "signals_active" => 1 << 63 | 5,
                _ => 7 + i as u64,
            };
            assert_eq!(r.get(name), Some(expected), "{name}");
        }
        assert_eq!(r.get("no_such_counter"), None);
        let mut buf = [0u8; STATE_BYTES];
        r.encode(&mut buf);
        let back = StateRecord::decode(&buf).unwrap();
        assert_eq!(back, r);
        assert!(back
            .row
            .iter()
            .zip(&row)
            .all(|(a, b)| a.to_bits() == b.to_bits()));
        // Each counter at the offset docs/recording.md gives.
        let at = |offset: usize| u64::from_le_bytes(buf[offset..offset + 8].try_into().unwrap());
        assert_eq!(at(4), 7, "seq");
        assert_eq!(at(20), 9 | 10 << 32, "flags, reserved");
        assert_eq!(at(36), 12, "inputs_accepted");
        assert_eq!(at(76), 17, "inputs_lost");
        assert_eq!(at(108), 1 << 63 | 5, "signals_active");
        assert_eq!(at(116), 22, "signal_changes");
        assert_eq!(
            f64::from_le_bytes(buf[124..132].try_into().unwrap()),
            row[0]
        );
        let true_at = 124 + 8 * ROW_LEN;
        assert_eq!(
            f64::from_le_bytes(buf[true_at + 8..true_at + 16].try_into().unwrap()),
            -1.5
        );
        // The struct format has one letter per field and covers every byte.
        let fmt = state_struct();
        assert_eq!(state_fields().len(), 16 + ROW_LEN + N_CHANNELS);
        assert_eq!(state_units().len(), state_fields().len());
        assert_eq!(fmt, format!("<4xQQII12Q{}d", ROW_LEN + N_CHANNELS));
        assert_eq!(
            STATE_BYTES,
            4 + 8 * 2 + 4 * 2 + 8 * 12 + 8 * (ROW_LEN + N_CHANNELS)
        );
        let flags = [FlagBit {
            mask: 1 << 7,
            name: "overturned",
            meaning: "the car overturned",
        }];
        let idl = state_idl(&flags);
        assert!(idl.contains("double q_theta_f; // [rad] q.theta_f"));
        assert!(idl.contains("double true_speed; // [m/s]"));
        assert!(idl.contains("//   bit 7 (128) overturned: the car overturned"));
        // One field line per field, in the order of the struct format.
        let idl_fields: Vec<&str> = idl
            .lines()
            .filter(|l| l.starts_with("    ") && l.contains("; //"))
            .map(|l| l.split(';').next().unwrap().split(' ').next_back().unwrap())
            .collect();
        assert_eq!(idl_fields, state_fields());
        assert_eq!(
            flags_json(&flags),
            r#"[{"bit":7,"mask":128,"name":"overturned","meaning":"the car overturned"}]"#
        );
        let i = InputRecord {
            seq: 3,
            values: [1.0, 2.0, -3.5, 0.25, 1e-300, -0.0],
        };
        let mut b = [0u8; INPUT_BYTES];
        i.encode(&mut b);
        assert_eq!(InputRecord::decode(&b), Some(i));
        assert!(StateRecord::decode(&b).is_none());
    }
}
