#!/usr/bin/env python3
"""A traction-control ECU for halfcar, a lock-step or real-time client (PyPI `iceoryx2`).

It reads only what an ECU has, the two wheel-speed *sensors* of the state
the model publishes (faulted, if a test makes a sensor lie), and sends the
rear drive torque. The front wheel is not driven, so it gives the car's
speed; the rear slip ratio is

    slip = (w_R - w_F) / max(w_F, W_MIN)        (both wheels the same radius)

and a PI controller cuts the driver's demand when the slip exceeds its
target:

    e = slip - target
    cut += ki * e * dt,  held in [0, demand]    (integral, no wind-up)
    T_R = clamp(demand - cut - kp * max(e, 0), 0, demand)

with `dt` the model time since the sample the controller read before (0
at the first): the integral is one of model time, so a test's step or
`--period` changes the sampling, not the gains.

Each request asks the model for `--period` steps with that torque (the
ECU's period), then reads the answer. The model stops at the test's end
and answers with FLAG_STOPPING; the controller then exits 0.

With `--real-time` it is a client of the clocked model instead: it reads
the newest sample of `<prefix>/state` (polling every 0.2 ms), computes the
torque for it and publishes it on `<prefix>/input`; the model applies the newest input
at the start of each period, so the torque acts up to a period (or a poll)
late. It exits 0 when a sample carries FLAG_STOPPING.

With `halfcar test` (the model's service prefix comes in HALFCAR_PREFIX):

    halfcar test examples/tests/tc-mu-drop.toml --lock-step \\
        --controller "python3 examples/python/traction_control.py --demand 300"
    halfcar test examples/tests/tc-launch.toml --real-time \\
        --controller "python3 examples/python/traction_control.py --real-time --demand 600"

By hand, against `halfcar run --lock-step --service-prefix tc --duration 60`:

    python3 examples/python/traction_control.py --prefix tc --demand 300 --end 4

Exit status: 0 at the model's stop (or `--end`), 2 when the model refused
a step, 3 when the model did not answer (or, in real time, published
nothing) within `--timeout`.
"""

import argparse
import ctypes
import json
import os
import sys
import time

import iceoryx2 as iox2

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from halfcar_payloads import (  # noqa: E402  (the payload mirrors)
    CHANNELS,
    FLAG_INPUT_REJECTED,
    FLAG_REQUEST_REJECTED,
    FLAG_STEP_ERROR,
    FLAG_STOPPING,
    InputSample,
    StateSample,
    StepRequest,
)
from halfcar_client import open_service  # noqa: E402

CH_WHEEL_SPEED_F, CH_WHEEL_SPEED_R = (CHANNELS.index(n) for n in ("wheel_speed_F", "wheel_speed_R"))


class TractionControl:
    """The PI slip controller; `read(time, w_F, w_R)` is one ECU period."""

    def __init__(self, demand, target, kp, ki, w_min):
        self.demand, self.target, self.kp, self.ki, self.w_min = demand, target, kp, ki, w_min
        self.cut = 0.0  # integral part of the cut [N·m]
        self.last_time = None  # model time of the sample read before [s]

    def read(self, time, w_f, w_r):
        """Rear torque [N·m] for the sample at model `time` [s]: the error
        integrated over the model time since the sample before."""
        dt = 0.0 if self.last_time is None else time - self.last_time
        self.last_time = time
        return self.torque(w_f, w_r, dt)

    def slip(self, w_f, w_r):
        """Rear slip ratio from the wheel-speed sensors [rad/s]."""
        return (w_r - w_f) / max(w_f, self.w_min)

    def torque(self, w_f, w_r, dt):
        """Rear torque [N·m] after `dt` seconds more of the error."""
        slip = self.slip(w_f, w_r)
        if slip != slip:  # NaN: a dead sensor; fail safe with no drive
            return 0.0
        e = slip - self.target
        self.cut = min(max(self.cut + self.ki * e * dt, 0.0), self.demand)
        return min(max(self.demand - self.cut - self.kp * max(e, 0.0), 0.0), self.demand)


def open_step_client(node, prefix, timeout):
    """A client of `<prefix>/step`, retrying until the model created it."""
    name = iox2.ServiceName.new(f"{prefix}/step")
    deadline = time.monotonic() + timeout
    while True:
        try:
            service = node.service_builder(name).request_response(StepRequest, StateSample).open()
            return service.client_builder().create()
        except iox2.RequestResponseOpenError as err:
            if time.monotonic() > deadline:
                raise SystemExit(f"cannot open {prefix}/step: {err} (is the lock-step model running?)")
            time.sleep(0.02)


def call(client, request, timeout):
    """Send one request and wait for its answer (None after `timeout` s)."""
    pending = client.send_copy(request)
    deadline = time.monotonic() + timeout
    while True:
        response = pending.receive()
        if response is not None:
            answer = StateSample.from_buffer_copy(response.payload().contents)
            return answer
        if time.monotonic() > deadline:
            return None
        time.sleep(0)  # yield; the model answers within microseconds


def run_real_time(node, args, ecu):
    """The ECU against the clocked model; returns (exit status, summary)."""
    state = open_service(node, f"{args.prefix}/state", StateSample, args.timeout)
    subscriber = state.subscriber_builder().create()
    publisher = open_service(node, f"{args.prefix}/input", InputSample, args.timeout) \
        .publisher_builder().create()
    seq, lowest, peak_slip, last, status = 0, args.demand, 0.0, None, 0
    deadline = time.monotonic() + args.timeout
    while True:
        newest = None
        while True:
            sample = subscriber.receive()
            if sample is None:
                break
            newest = StateSample.from_buffer_copy(sample.payload().contents)
            del sample
        if newest is None or (last is not None and newest.step == last.step
                              and not newest.flags & FLAG_STOPPING):
            # Nothing new (the model republishes its state while it waits).
            if time.monotonic() > deadline:
                print(f"traction_control: nothing new on {args.prefix}/state within "
                      f"{args.timeout} s", file=sys.stderr)
                return 3, {"inputs": seq}
            time.sleep(0.0002)
            continue
        deadline = time.monotonic() + args.timeout
        if newest.flags & FLAG_STOPPING or (args.end is not None and newest.time >= args.end - 1e-9):
            last = newest
            break
        if newest.flags & FLAG_STEP_ERROR:
            print(f"traction_control: the model refused a step at t = {newest.time} s", file=sys.stderr)
            status = 2
            last = newest
            break
        last = newest
        w_f, w_r = newest.outputs[CH_WHEEL_SPEED_F], newest.outputs[CH_WHEEL_SPEED_R]
        torque = ecu.read(newest.time, w_f, w_r)
        lowest = min(lowest, torque)
        peak_slip = max(peak_slip, ecu.slip(w_f, w_r))
        seq += 1
        publisher.send_copy(InputSample(seq=seq, torque=(ctypes.c_double * 2)(0.0, torque)))
    return status, {"inputs": seq, "time_s": last.time, "lowest_torque": lowest,
                    "peak_sensed_slip": peak_slip}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prefix", default=os.environ.get("HALFCAR_PREFIX", "halfcar"),
                    help="service prefix (default: $HALFCAR_PREFIX, else halfcar)")
    ap.add_argument("--demand", type=float, default=300.0, help="driver's rear torque demand [N·m]")
    ap.add_argument("--target", type=float, default=0.10, help="rear slip ratio the ECU allows [1]")
    ap.add_argument("--kp", type=float, default=1500.0, help="proportional cut [N·m per unit slip]")
    ap.add_argument("--ki", type=float, default=30000.0, help="integral cut [N·m per unit slip per s]")
    ap.add_argument("--w-min", type=float, default=5.0,
                    help="front wheel speed below which slip is taken over this [rad/s]")
    ap.add_argument("--period", type=int, default=1, help="model steps per ECU period (1-10000)")
    ap.add_argument("--end", type=float, help="stop after this model time [s] (default: the model's stop)")
    ap.add_argument("--timeout", type=float, default=10.0, help="longest wait for the model [s]")
    ap.add_argument("--real-time", action="store_true",
                    help="a client of the clocked model (`halfcar run`, `halfcar test --real-time`): "
                         "read <prefix>/state, publish on <prefix>/input")
    args = ap.parse_args()
    if not 1 <= args.period <= 10000:
        raise SystemExit(f"--period must be between 1 and 10000 steps, not {args.period}")

    iox2.set_log_level(iox2.LogLevel.Error)
    node = iox2.NodeBuilder.new().create(iox2.ServiceType.Ipc)
    ecu = TractionControl(args.demand, args.target, args.kp, args.ki, args.w_min)
    if args.real_time:
        status, summary = run_real_time(node, args, ecu)
        print(json.dumps({"controller": "traction_control", "mode": "real-time", **summary}))
        return status
    client = open_step_client(node, args.prefix, args.timeout)

    # The state now: a request of 0 steps.
    state = call(client, StepRequest(steps=0), args.timeout)
    if state is None:
        print(f"traction_control: no answer from {args.prefix}/step", file=sys.stderr)
        return 3
    seq, torque, lowest, peak_slip, status = 0, args.demand, args.demand, 0.0, 0
    while not state.flags & FLAG_STOPPING and (args.end is None or state.time < args.end - 1e-9):
        w_f, w_r = state.outputs[CH_WHEEL_SPEED_F], state.outputs[CH_WHEEL_SPEED_R]
        torque = ecu.read(state.time, w_f, w_r)
        lowest = min(lowest, torque)
        peak_slip = max(peak_slip, ecu.slip(w_f, w_r))
        seq += 1
        request = StepRequest(steps=args.period)
        request.input.seq = seq
        request.input.torque[1] = torque
        state = call(client, request, args.timeout)
        if state is None:
            print(f"traction_control: the model did not answer within {args.timeout} s", file=sys.stderr)
            return 3
        if state.flags & (FLAG_STEP_ERROR | FLAG_INPUT_REJECTED | FLAG_REQUEST_REJECTED):
            print(f"traction_control: the model refused the request (flags {state.flags:#x}) "
                  f"at t = {state.time} s", file=sys.stderr)
            status = 2
            break
    print(json.dumps({"controller": "traction_control", "requests": seq, "time_s": state.time,
                      "lowest_torque": lowest, "peak_sensed_slip": peak_slip}))
    return status


if __name__ == "__main__":
    sys.exit(main())
