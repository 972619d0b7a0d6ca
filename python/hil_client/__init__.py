"""Put your own controller in the loop of a `hil run`.

    import hil_client
    with hil_client.attach("out/case1/lockstep", name="my-controller") as s:
        for m in s.measurements():          # controller frames, then the final one
            if m.is_final:
                break
            s.send(m.frame, [throttle, elevator_deg, aileron_deg, rudder_deg])

Start the run first (`hil run --controller external`), or the client first: `attach`
waits for the run's `DIR/attach.json` (an earlier run's file, whose launcher is gone, is
not taken). The contract (topics, layouts, units, limits, signs, the reference, the frame
protocol in each mode) is docs/wire.md.

Each measurement of a controller frame carries the scenario's reference at that frame
(`m.reference_rad`: the built-in command filter's output, what tracking is measured
against; `m.command_rad`: the raw commanded steps). `send` refuses a command that is not
finite or outside the channel's limits (`Session.limits`, `Session.clip`) with HilError
naming the channel; the run would abort on it.
"""

import ctypes
import dataclasses
import json
import math
import os
import time

import iceoryx2 as iox2

from . import samples
from .samples import Command, Measurement as MeasurementSample

__all__ = [
    "attach", "Session", "Measurement", "HilError", "RunGone", "STATE_NAMES", "COMMAND_NAMES",
    "pin_to_core", "set_realtime_priority", "samples",
]

FORMAT = "hil-attach/2"
COMMAND_NAMES = ("throttle", "elevator_deg", "aileron_deg", "rudder_deg")

# The 13 states, in the model's order and units.
STATE_NAMES = (
    "vt_ft_s", "alpha_rad", "beta_rad", "phi_rad", "theta_rad", "psi_rad",
    "p_rad_s", "q_rad_s", "r_rad_s", "north_ft", "east_ft", "altitude_ft", "power_pct",
)
VT, ALPHA, BETA, PHI, THETA, PSI, P, Q, R, NORTH, EAST, ALTITUDE, POWER = range(13)

# Telemetry fields of a command a controller may fill (arrays of the Rust sample).
TELEMETRY = (
    "reference_rad", "virtual_rates_rad_s", "nn1_output", "nn2_output", "eps1", "eps2",
    "nn_norms", "condition", "nominal1", "prediction1", "nominal2", "prediction2",
    "hidden_sd_units", "hidden_sd_steps", "weight_change", "effectiveness",
)


class HilError(Exception):
    """A run could not be attached to, or a sample not sent."""


class RunGone(HilError):
    """The run ended or died while the session waited for it."""


@dataclasses.dataclass
class Measurement:
    """One measurement of the run."""

    frame: int
    sim_time_s: float
    measured: tuple  # the 13 states, in the model's order and units (STATE_NAMES)
    is_controller_frame: bool
    is_final: bool
    publish_ns: int  # the sensor's CLOCK_MONOTONIC publish time
    recv_ns: int  # when this session received it (same clock)
    # The scenario's reference at this controller frame [alpha, beta, phi] rad: the built-in
    # command filter's output (what tracking is measured against) and the raw command.
    # None on frames between controller frames and on the final marker.
    reference_rad: tuple = None
    command_rad: tuple = None


def pin_to_core(core):
    """Pin this process to CPU `core` (os.sched_setaffinity). Pick one the run does not
    use: `hil run` prints the chain's core, and `hil doctor` lists the isolated ones."""
    os.sched_setaffinity(0, {int(core)})


def set_realtime_priority(priority=80):
    """Run this process under SCHED_FIFO at `priority` (1-99): needs root or
    CAP_SYS_NICE (or an rtprio limit, `ulimit -r`). Raises HilError saying so if refused."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(priority)))
    except PermissionError as e:
        raise HilError(
            f"SCHED_FIFO {priority} refused ({e}): run as root, give the interpreter "
            "CAP_SYS_NICE, or raise `ulimit -r`"
        ) from e


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _now_ns():
    return time.clock_gettime_ns(time.CLOCK_MONOTONIC)


def attach(run_dir, name="python", timeout_s=30.0):
    """Attach to the run writing into `run_dir` (its `attach.json`), as node `name`.
    Waits up to `timeout_s` for the run to be there."""
    return Session(run_dir, name, timeout_s)


class Session:
    """An external controller's connection to one run."""

    def __init__(self, run_dir, name, timeout_s=30.0):
        self.run_dir = os.fspath(run_dir)
        path = os.path.join(self.run_dir, "attach.json")
        until = time.monotonic() + timeout_s
        self.attach_info = a = self._wait_live(path, until)
        self.run_id = int(a["run_id"], 16)
        self.decimation = int(a["decimation"])
        self.frames = int(a["frames"])
        self.base_period_s = float(a["base_period_s"])
        self.controller_period_s = float(a["controller_period_s"])
        self.mode = a["mode"]
        self.scenario_path = a["scenario"]
        self.trim_state = tuple(a["trim_state"])
        self.trim_control = tuple(a["trim_control"])
        self.commands = a["commands"]  # name, min, max, rate_limit_per_s, positive
        self.limits = tuple((c["min"], c["max"]) for c in self.commands)
        ref = a["reference"]
        self._ref_filtered = ref["filtered_rad"]
        self._ref_command = ref["command_rad"]
        self._poll = a["wakeup"] == "poll"
        iox2.set_log_level(iox2.LogLevel.Error)
        cfg = iox2.config.default()
        cfg.global_cfg.prefix = iox2.FileName.new(a["prefix"])
        cfg.global_cfg.root_path = iox2.Path.new(a["root_path"])
        self._node = (
            iox2.NodeBuilder.new()
            .name(iox2.NodeName.new(name))
            .config(cfg)
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .create(iox2.ServiceType.Ipc)
        )
        m, c = a["measurement"], a["command"]
        self._check_type(m, MeasurementSample)
        self._check_type(c, Command)
        self._msvc = self._open(m["service"], MeasurementSample, until)
        self._sub = self._msvc.subscriber_builder().buffer_size(min(256, a["subscriber_max_buffer_size"])).create()
        csvc = self._open(c["service"], Command, until)
        strategy = (
            iox2.BackpressureStrategy.RetryUntilDelivered
            if a["delivery"] == "lossless"
            else iox2.BackpressureStrategy.DiscardData
        )
        self._pub = csvc.publisher_builder().backpressure_strategy(strategy).create()
        self._listener = None if self._poll else self._open_event(m["event"], until).listener_builder().create()
        self._notifier = None if self._poll else self._open_event(c["event"], until).notifier_builder().create()
        self._received = {}  # frame -> (publish_ns, recv_ns) of the controller frames pending
        self._done = False

    @staticmethod
    def _wait_live(path, until):
        """The run's attach file once it is there and its run is live (its launcher alive,
        its domain present); an earlier run's file is waited past, not taken."""
        why = "no run to attach to (start `hil run --controller external`)"
        while True:
            try:
                with open(path) as f:
                    a = json.load(f)
                if a.get("format") != FORMAT:
                    raise HilError(f"{path}: format {a.get('format')!r}, this hil_client reads {FORMAT}")
                if _alive(int(a["launcher_pid"])) and os.path.isdir(a["root_path"]):
                    return a
                why = f"its run is over (launcher {a['launcher_pid']} gone); waiting for a new one"
            except FileNotFoundError:
                pass
            except (json.JSONDecodeError, KeyError, ValueError) as e:
                why = f"unreadable ({e})"
            if time.monotonic() > until:
                raise HilError(f"{path}: {why}")
            time.sleep(0.05)

    @staticmethod
    def _check_type(topic, cls):
        if topic["type_name"] != cls.type_name() or topic["size"] != ctypes.sizeof(cls):
            raise HilError(
                f"the run's {topic['service']} carries {topic['type_name']} ({topic['size']} bytes); "
                f"this hil_client has {cls.type_name()} ({ctypes.sizeof(cls)} bytes): use the matching version"
            )

    def _open(self, service, cls, until):
        while True:
            try:
                return self._node.service_builder(iox2.ServiceName.new(service)).publish_subscribe(cls).open()
            except Exception as e:  # the run may still be setting up its services
                if time.monotonic() > until:
                    raise HilError(f"cannot open {service}: {e}") from e
                time.sleep(0.05)

    def _open_event(self, service, until):
        while True:
            try:
                return self._node.service_builder(iox2.ServiceName.new(service)).event().open()
            except Exception as e:
                if time.monotonic() > until:
                    raise HilError(f"cannot open {service}: {e}") from e
                time.sleep(0.05)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        """Leave the run (ports and node are released)."""
        for port in ("_notifier", "_listener", "_pub", "_sub"):
            p = getattr(self, port, None)
            if p is not None:
                p.delete()
                setattr(self, port, None)
        # The node goes when its last reference does.
        self._node = None

    def _sensor_alive(self):
        return self._msvc.dynamic_config.number_of_publishers > 0

    def measurements(self, every_frame=False):
        """The run's measurements, in order: controller frames (every frame with
        `every_frame`), then the final marker (`is_final`), after which the run is over.
        Blocks until the next one; raises RunGone if the run dies meanwhile."""
        gone_since = None
        while not self._done:
            got = False
            while True:
                sample = self._sub.receive()
                if sample is None:
                    break
                got = True
                recv = _now_ns()
                p = sample.payload().contents
                h = p.header
                run_id, frame, t, pub, flags = h.run_id, h.frame, h.sim_time_s, h.publish_ns, p.flags
                measured = tuple(p.measured) if not flags & samples.FINAL else ()
                sample.delete()
                if run_id != self.run_id:
                    continue
                fin = bool(flags & samples.FINAL)
                ctl = frame % self.decimation == 0 and not fin
                if ctl:
                    self._received[frame] = (pub, recv)
                if fin:
                    self._done = True
                    self._send_final(frame, flags & samples.DIVERGED)
                if fin or ctl or every_frame:
                    ref = cmd = None
                    if ctl:
                        i = frame // self.decimation
                        if i < len(self._ref_filtered):
                            ref, cmd = tuple(self._ref_filtered[i]), tuple(self._ref_command[i])
                    yield Measurement(frame, t, measured, ctl, fin, pub, recv, ref, cmd)
                if fin:
                    return
            if got:
                gone_since = None
                continue
            if not self._sensor_alive():
                gone_since = gone_since or time.monotonic()
                if time.monotonic() - gone_since > 1.0:
                    raise RunGone(f"the run in {self.run_dir} is gone (its sensor left)")
            if self._listener is not None:
                self._listener.timed_wait(iox2.Duration.from_millis(100))
            else:
                time.sleep(50e-6)

    def _send_final(self, frame, diverged):
        """Forward the run's FINAL marker on the command topic, as every stage does: the
        actuator (and the launcher) end the run on it."""
        c = Command()
        c.flags = samples.FINAL | diverged
        c.header.run_id = self.run_id
        c.header.frame = frame
        c.header.sim_time_s = frame * self.base_period_s
        c.header.publish_ns = _now_ns()
        self._publish(c)

    def _publish(self, c):
        sample = self._pub.loan_uninit()
        sample = sample.write_payload(c)
        sample.send()
        if self._notifier is not None:
            self._notifier.notify()

    def place_like_builtin(self):
        """Run this process where and as the built-in controller would in this run (real
        time: its core, SCHED_FIFO priority, mlockall; attach.json's `placement`), so that
        its hops are measured on the same terms. Nothing in lockstep. Raises HilError
        naming the step refused (CAP_SYS_NICE, CAP_IPC_LOCK, or root)."""
        p = self.attach_info.get("placement")
        if not p:
            return
        if p.get("core") is not None:
            pin_to_core(p["core"])
        if p.get("fifo_priority") is not None:
            set_realtime_priority(p["fifo_priority"])
        if p.get("lock_memory"):
            libc = ctypes.CDLL(None, use_errno=True)
            if libc.mlockall(3) != 0:  # MCL_CURRENT | MCL_FUTURE
                raise HilError(f"mlockall refused ({os.strerror(ctypes.get_errno())}): needs CAP_IPC_LOCK or a memlock limit")

    def clip(self, command):
        """`command` with each channel clipped to its limits (`self.limits`)."""
        return [min(max(float(v), lo), hi) for v, (lo, hi) in zip(command, self.limits)]

    def send(self, frame, command, **telemetry):
        """Publish the command for controller frame `frame`:
        `[throttle, elevator_deg, aileron_deg, rudder_deg]`, each finite and within its
        limits (`self.limits`; `self.clip` clips), or HilError names the channel: the run
        would abort on it. Signs: `self.commands[i]["positive"]` (docs/wire.md). Optional
        telemetry (arrays of Command's fields, e.g. `reference_rad=(a, b, p)`, the
        controller's own view) is recorded like the built-in law's."""
        if len(command) != 4:
            raise HilError(f"command: 4 values [throttle, elevator_deg, aileron_deg, rudder_deg], got {len(command)}")
        values = [float(v) for v in command]
        for name, v, (lo, hi) in zip(COMMAND_NAMES, values, self.limits):
            if not math.isfinite(v):
                raise HilError(f"command for frame {frame}: {name} = {v} is not finite")
            if not lo <= v <= hi:
                raise HilError(f"command for frame {frame}: {name} = {v} is outside {lo} ..= {hi}")
        start = _now_ns()
        c = Command()
        c.command[:] = values
        for k, v in telemetry.items():
            if k not in TELEMETRY:
                raise HilError(f"unknown telemetry field {k!r}; known: {', '.join(TELEMETRY)}")
            getattr(c, k)[:] = [float(x) for x in v]
        c.flags = samples.FRESH
        pub_ns, recv_ns = self._received.pop(frame, (None, None))
        if recv_ns is not None:
            c.hop_in_ns = max(0, recv_ns - pub_ns)
            c.compute_ns = max(0, start - recv_ns)
        for f in [f for f in self._received if f < frame]:
            del self._received[f]
        c.header.run_id = self.run_id
        c.header.frame = frame
        c.header.sim_time_s = frame * self.base_period_s
        c.header.publish_ns = _now_ns()
        self._publish(c)
