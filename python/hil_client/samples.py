"""ctypes copies of the run's samples (`hil ipc layout --json` prints the Rust originals;
the test suite checks every size and field offset against it). Field order, units and
meaning: docs/wire.md."""

import ctypes

u32, u64, f64 = ctypes.c_uint32, ctypes.c_uint64, ctypes.c_double

# Flag bits of the samples' `flags`.
FINAL = 1
DIVERGED = 2
PREV_MISSED = 4
FRESH = 8
HELD = 16
COMMAND_RECEIVED = 32


class Header(ctypes.Structure):
    """Common header of every sample."""

    _fields_ = [
        ("run_id", u64),
        ("frame", u64),
        ("sim_time_s", f64),
        ("publish_ns", u64),
    ]


class PlantState(ctypes.Structure):
    """plant -> sensor: the true state x(t_k)."""

    _fields_ = [
        ("header", Header),
        ("state", f64 * 13),
        ("effectiveness", f64 * 3),
        ("applied_prev", f64 * 4),
        ("turnaround_prev_ns", u64),
        ("hop_in_prev_ns", u64),
        ("compute_prev_ns", u64),
        ("wake_late_ns", u64),
        ("flags", u32),
        ("misses", u32),
        ("late_discarded", u32),
        ("rejected", u32),
    ]

    @staticmethod
    def type_name():
        return "hil::PlantStateV1"


class Measurement(ctypes.Structure):
    """sensor -> controller: the measurement y(t_k)."""

    _fields_ = [
        ("header", Header),
        ("measured", f64 * 13),
        ("hop_in_ns", u64),
        ("compute_ns", u64),
        ("flags", u32),
        ("rejected", u32),
    ]

    @staticmethod
    def type_name():
        return "hil::MeasurementV1"


class Command(ctypes.Structure):
    """controller -> actuator: the command of a controller frame, and the law's telemetry
    (zero where a controller has none)."""

    _fields_ = [
        ("header", Header),
        ("command", f64 * 4),
        ("reference_rad", f64 * 3),
        ("virtual_rates_rad_s", f64 * 3),
        ("nn1_output", f64 * 3),
        ("nn2_output", f64 * 3),
        ("eps1", f64 * 3),
        ("eps2", f64 * 3),
        ("nn_norms", f64 * 4),
        ("condition", f64 * 2),
        ("nominal1", f64 * 3),
        ("prediction1", f64 * 3),
        ("nominal2", f64 * 3),
        ("prediction2", f64 * 3),
        ("hidden_sd_units", f64 * 2),
        ("hidden_sd_steps", f64 * 2),
        ("weight_change", f64 * 4),
        ("effectiveness", f64 * 3),
        ("hop_in_ns", u64),
        ("compute_ns", u64),
        ("flags", u32),
        ("saturated", u32),
        ("rejected", u32),
        ("reserved", u32),
    ]

    @staticmethod
    def type_name():
        return "hil::CommandV2"


class Surfaces(ctypes.Structure):
    """actuator -> plant: the surface positions for frame k."""

    _fields_ = [
        ("header", Header),
        ("positions", f64 * 4),
        ("hop_in_ns", u64),
        ("compute_ns", u64),
        ("flags", u32),
        ("rejected", u32),
    ]

    @staticmethod
    def type_name():
        return "hil::SurfacesV1"


class RunControl(ctypes.Structure):
    """launcher -> everyone: START (with t0) and STOP."""

    _fields_ = [
        ("run_id", u64),
        ("command", u32),
        ("reserved", u32),
        ("t0_ns", u64),
    ]

    @staticmethod
    def type_name():
        return "hil::RunControlV1"


class StatLine(ctypes.Structure):
    """One measurement's figures in a ProcessStats sample [ns]."""

    _fields_ = [
        ("measurement", u32),
        ("reserved", u32),
        ("count", u64),
        ("p50", u64),
        ("p99", u64),
        ("p999", u64),
        ("max", u64),
        ("total_count", u64),
        ("total_p99", u64),
        ("total_max", u64),
    ]


class ProcessStats(ctypes.Structure):
    """Each process, once per simulated second: its running percentiles and counters."""

    _fields_ = [
        ("header", Header),
        ("process", u32),
        ("flags", u32),
        ("frames", u64),
        ("interval_ns", u64),
        ("misses", u64),
        ("late_discarded", u64),
        ("rejected", u64),
        ("lines", StatLine * 4),
    ]

    @staticmethod
    def type_name():
        return "hil::ProcessStatsV1"


class LinkTiming(ctypes.Structure):
    """plant host's link -> launcher and recorder: the timing of one command that crossed
    the link (controller-host figures are durations on its own clock)."""

    _fields_ = [
        ("header", Header),
        ("rtt_ns", u64),
        ("far_ns", u64),
        ("far_hop_in_ns", u64),
        ("far_compute_ns", u64),
        ("far_hop_out_ns", u64),
        ("hop_sensor_link_ns", u64),
        ("sent", u64),
        ("received", u64),
        ("gaps", u64),
        ("flags", u32),
        ("reserved", u32),
    ]

    @staticmethod
    def type_name():
        return "hil::LinkTimingV1"


class SimFrames(ctypes.Structure):
    """hil sim -> recorder: up to 32 consecutive frames in one sample, each as the four
    chain topics carry it (has_command[i] is 1 on controller frames). Internal to hil sim
    and the recorder; the process set never publishes it."""

    CAPACITY = 32
    _fields_ = [
        ("header", Header),
        ("count", u32),
        ("flags", u32),
        ("has_command", ctypes.c_uint8 * 32),
        ("states", PlantState * 32),
        ("measurements", Measurement * 32),
        ("commands", Command * 32),
        ("surfaces", Surfaces * 32),
    ]

    @staticmethod
    def type_name():
        return "hil::SimFramesV1"


# The Rust type name (as `hil ipc layout` gives it) of each class.
TYPES = {
    "PlantState": PlantState,
    "Measurement": Measurement,
    "Command": Command,
    "Surfaces": Surfaces,
    "RunControl": RunControl,
    "StatLine": StatLine,
    "ProcessStats": ProcessStats,
    "LinkTiming": LinkTiming,
    "SimFrames": SimFrames,
}


def flat_fields(cls, prefix="", base=0):
    """`(name, offset, size)` of every field, the header flattened as `header.frame` like
    `hil ipc layout` prints it."""
    out = []
    for name, ctype in cls._fields_:
        f = getattr(cls, name)
        if ctype is Header:
            out.extend(flat_fields(Header, prefix + name + ".", base + f.offset))
        else:
            out.append((prefix + name, base + f.offset, f.size))
    return out
