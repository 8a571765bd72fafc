#!/usr/bin/env python3
"""Read a halfcar MCAP recording with the `mcap` package (PyPI) and the
standard library only; see docs/recording.md.

    python3 read_recording.py run.mcap                 # summary as JSON
    python3 read_recording.py run.mcap --csv run.csv   # and compare with a CSV, bit for bit

The state messages are plain little-endian CDR; each channel's metadata
carries its Python `struct` format (`struct`) and field names (`fields`),
so a sample is `dict(zip(fields, struct.unpack(fmt, message.data)))`.

The file is read as a stream of records, so a recording whose writer was
killed is read up to its last complete chunk; `error` then says where the
file ended.
"""

import argparse
import json
import math
import struct
import sys

from mcap.reader import make_reader
from mcap.records import Channel, Message, Metadata
from mcap.stream_reader import StreamReader


def read(path):
    """Channels, metadata and messages, in file order, up to the first
    record that cannot be read."""
    channels, metadata, messages, error = {}, {}, [], None
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f).records:
                if isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Metadata):
                    metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Message):
                    messages.append(record)
        except Exception as e:  # the end of a truncated file
            error = f"{type(e).__name__}: {e}"
    return channels, metadata, messages, error


def states(channels, messages, topic="/halfcar/state"):
    """The state samples as dicts (field name -> value)."""
    ids = {c.id: c for c in channels.values() if c.topic == topic}
    out = []
    for m in messages:
        c = ids.get(m.channel_id)
        if c is None:
            continue
        fmt, fields = c.metadata["struct"], c.metadata["fields"].split(",")
        out.append(dict(zip(fields, struct.unpack(fmt, m.data))))
    return out


def same_bits(a, b):
    if math.isnan(a) and math.isnan(b):
        return True
    return struct.pack("<d", a) == struct.pack("<d", b)


def compare_csv(samples, csv_path):
    """Every CSV row against the recorded row of the same index, bit for bit."""
    with open(csv_path) as f:
        header = f.readline().rstrip("\n").split(",")
        names = [h.split(" [")[0].replace(".", "_") for h in header]
        rows = [line.rstrip("\n").split(",") for line in f if line.strip()]
    missing = [n for n in names if samples and n not in samples[0]]
    result = {"csv_rows": len(rows), "csv_columns": len(names), "missing_columns": missing}
    if missing or len(rows) != len(samples):
        result["csv_equal"] = False
        return result
    for i, (row, s) in enumerate(zip(rows, samples)):
        for name, text in zip(names, row):
            if not same_bits(float(text), s[name]):
                result["csv_equal"] = False
                result["first_difference"] = {
                    "row": i, "column": name, "csv": text, "recorded": repr(s[name]),
                }
                return result
    result["csv_equal"] = True
    return result


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--csv", help="compare every state with this CSV of the same run")
    args = ap.parse_args()

    channels, metadata, messages, error = read(args.file)
    samples = states(channels, messages)
    seqs = [s["seq"] for s in samples]
    gaps = sum(1 for a, b in zip(seqs, seqs[1:]) if b != a + 1)
    times = [s["time"] for s in samples]
    topics = {c.id: c.topic for c in channels.values()}
    events = [json.loads(m.data) for m in messages if topics.get(m.channel_id) == "/halfcar/event"]
    out = {
        "states": len(samples),
        "seq_first": seqs[0] if seqs else None,
        "seq_last": seqs[-1] if seqs else None,
        "gaps": gaps,
        "time_first": times[0] if times else None,
        "time_last": times[-1] if times else None,
        "time_nondecreasing": all(b >= a for a, b in zip(times, times[1:])),
        "inputs": sum(1 for m in messages if topics.get(m.channel_id) == "/halfcar/input"),
        "events": events,
        "topics": sorted(set(topics.values())),
        "schemas": sorted({c.metadata.get("struct", "") for c in channels.values()} - {""}),
        "metadata": metadata.get("halfcar", {}),
        "error": error,
    }
    if samples:
        out["last"] = {k: samples[-1][k] for k in ("seq", "time", "speed", "pitch", "normal_force_F", "normal_force_R")}
    if error is None:
        # A complete file: the indexed reader of the same package agrees.
        with open(args.file, "rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            out["indexed_messages"] = sum(1 for _ in reader.iter_messages(topics=["/halfcar/state"]))
            out["statistics_messages"] = summary.statistics.message_count if summary and summary.statistics else None
    if args.csv:
        out.update(compare_csv(samples, args.csv))
    json.dump(out, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main()
