"""The messages of steady's services, declared as docs/ipc.md gives them.

Each is a ctypes structure with the iceoryx2 type name of its Rust twin (`steady::Name`);
tests/test_layouts.py checks every size, offset and type name against the Rust build.
"""

import ctypes

PROTOCOL_VERSION = 5

F3 = ctypes.c_double * 3
F4I = ctypes.c_int64 * 4
REASON = ctypes.c_uint8 * 120


def _text(raw) -> str:
    data = bytes(raw)
    return data.split(b"\0", 1)[0].decode("utf-8", errors="replace")


class _Message(ctypes.Structure):
    @classmethod
    def type_name(cls) -> str:
        return "steady::" + cls.__name__

    def copy(self):
        """A copy owned by Python, out of the shared memory the sample lives in."""
        return type(self).from_buffer_copy(bytes(memoryview(self).cast("B")))


class Telemetry(_Message):
    _fields_ = [
        ("protocol_version", ctypes.c_uint32),
        ("mode", ctypes.c_uint32),
        ("cycle", ctypes.c_uint64),
        ("time_ns", ctypes.c_uint64),
        ("q_rad", F3),
        ("x_m", F3),
        ("x_d_m", F3),
        ("tau_nm", F3),
        ("learned_force_n", F3),
        ("payload_estimate_kg", ctypes.c_double),
        ("fault_bits", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("wake_latency_ns", ctypes.c_int64),
        ("compute_ns", ctypes.c_int64),
        ("sensor_to_actuator_ns", ctypes.c_int64),
        ("period_ns", ctypes.c_int64),
        ("control_step", ctypes.c_uint64),
        ("winding_heat", F3),
    ]


class DaemonRequest(_Message):
    _fields_ = [
        ("protocol_version", ctypes.c_uint32),
        ("kind", ctypes.c_uint32),
        ("given", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("values", ctypes.c_double * 6),
    ]


class DaemonStatus(_Message):
    _fields_ = [
        ("protocol_version", ctypes.c_uint32),
        ("result", ctypes.c_uint32),
        ("reason", REASON),
        ("mode", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("fault_bits", ctypes.c_uint32),
        ("plant_restarts", ctypes.c_uint32),
        ("cycle", ctypes.c_uint64),
        ("overruns", ctypes.c_uint64),
        ("stale_samples", ctypes.c_uint64),
        ("rejected_messages", ctypes.c_uint64),
        ("last_sample_cycle", ctypes.c_uint64),
        ("fault_cycle", ctypes.c_uint64),
        ("x_m", F3),
        ("x_d_m", F3),
        ("set_point_m", F3),
        ("learned_force_n", F3),
        ("payload_estimate_kg", ctypes.c_double),
        ("stiffness_n_per_m", ctypes.c_double),
        ("damping_n_s_per_m", ctypes.c_double),
        ("eta", ctypes.c_double),
        ("gamma", ctypes.c_double),
        ("t_it_s", ctypes.c_double),
        ("wake_latency_ns", F4I),
        ("compute_ns", F4I),
        ("fault_reason", REASON),
        ("calibration_id", ctypes.c_uint64),
        ("winding_heat", F3),
    ]

    @property
    def reason_text(self) -> str:
        return _text(self.reason)

    @property
    def fault_reason_text(self) -> str:
        return _text(self.fault_reason)


class PlantRequest(_Message):
    _fields_ = [
        ("protocol_version", ctypes.c_uint32),
        ("kind", ctypes.c_uint32),
        ("values", ctypes.c_double * 6),
    ]


class PlantStatus(_Message):
    _fields_ = [
        ("protocol_version", ctypes.c_uint32),
        ("result", ctypes.c_uint32),
        ("reason", REASON),
        ("backend", ctypes.c_uint32),
        ("clock", ctypes.c_uint32),
        ("plant_time_ns", ctypes.c_uint64),
        ("samples", ctypes.c_uint64),
        ("commands", ctypes.c_uint64),
        ("watchdog_trips", ctypes.c_uint64),
        ("rejected_messages", ctypes.c_uint64),
        ("payload_kg", ctypes.c_double),
        ("q_rad", F3),
        ("x_m", F3),
        ("session_id", ctypes.c_uint64),
        ("session_refusals", ctypes.c_uint64),
        ("unsent_seq_refusals", ctypes.c_uint64),
    ]

    @property
    def reason_text(self) -> str:
        return _text(self.reason)


class StatsRequest(_Message):
    _fields_ = [
        ("protocol_version", ctypes.c_uint32),
        ("reset", ctypes.c_uint32),
        ("hdr_path", REASON),
    ]


class Percentiles(_Message):
    _fields_ = [
        ("count", ctypes.c_uint64),
        ("p50", ctypes.c_int64),
        ("p90", ctypes.c_int64),
        ("p99", ctypes.c_int64),
        ("p999", ctypes.c_int64),
        ("p9999", ctypes.c_int64),
        ("max", ctypes.c_int64),
    ]


class LoopStats(_Message):
    _fields_ = [
        ("protocol_version", ctypes.c_uint32),
        ("result", ctypes.c_uint32),
        ("reason", REASON),
        ("cycles", ctypes.c_uint64),
        ("overruns", ctypes.c_uint64),
        ("stale_cycles", ctypes.c_uint64),
        ("dropped_records", ctypes.c_uint64),
        ("wake_latency", Percentiles),
        ("compute", Percentiles),
        ("sensor_to_actuator", Percentiles),
        ("period", Percentiles),
        ("step", Percentiles),
        ("rt_system_allocations", ctypes.c_uint64),
        ("rt_pool_allocations", ctypes.c_uint64),
    ]

    @property
    def reason_text(self) -> str:
        return _text(self.reason)


class EncoderSample(_Message):
    _fields_ = [
        ("protocol_version", ctypes.c_uint32),
        ("status", ctypes.c_uint32),
        ("seq", ctypes.c_uint64),
        ("applied_command_seq", ctypes.c_uint64),
        ("plant_time_ns", ctypes.c_uint64),
        ("counts", ctypes.c_int64 * 3),
        ("publish_time_ns", ctypes.c_uint64),
        ("command_latency_ns", ctypes.c_int64),
        ("calibration_id", ctypes.c_uint64),
    ]


class DacCommand(_Message):
    _fields_ = [
        ("protocol_version", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("answers_seq", ctypes.c_uint64),
        ("daemon_time_ns", ctypes.c_uint64),
        ("dac", ctypes.c_int32 * 3),
        ("reserved", ctypes.c_uint32),
        ("session_id", ctypes.c_uint64),
    ]


class PlantInfo(_Message):
    _fields_ = [
        ("protocol_version", ctypes.c_uint32),
        ("backend", ctypes.c_uint32),
        ("clock", ctypes.c_uint32),
        ("dac_bits", ctypes.c_uint32),
        ("period_ns", ctypes.c_uint64),
        ("calibration_id", ctypes.c_uint64),
        ("counts_per_motor_rev", F3),
        ("capstan_ratio", F3),
        ("direction", ctypes.c_int32 * 3),
        ("reserved", ctypes.c_uint32),
        ("zero_offset_counts", ctypes.c_int64 * 3),
        ("torque_constant_nm_per_a", F3),
        ("dac_full_scale_v", ctypes.c_double),
        ("amplifier_a_per_v", ctypes.c_double),
    ]


ALL = [
    EncoderSample,
    DacCommand,
    Telemetry,
    DaemonRequest,
    DaemonStatus,
    PlantRequest,
    PlantStatus,
    PlantInfo,
    StatsRequest,
    Percentiles,
    LoopStats,
]

MODES = ["waiting", "starting", "holding", "tracking", "interaction", "fault", "shutting_down"]


class DaemonKind:
    STATUS = 1
    PHRI_ON = 2
    PHRI_OFF = 3
    HOLD = 4
    SET_POINT = 5
    TRACK_CONCAVE_SQUARE = 6
    LEARN_ON = 7
    LEARN_OFF = 8
    LEARN_RESET = 9
    LEARN_LOAD = 10
    SET_GAINS = 11
    RESET_FAULT = 12


class PlantKind:
    STATUS = 1
    ATTACH_PAYLOAD = 2
    DETACH_PAYLOAD = 3
    PUSH = 4
    GUIDE = 5


class StatusFlags:
    PHRI_ENABLED = 1
    LEARNING_ENABLED = 2
    LOCKSTEP = 4
    SCHED_FIFO = 8
    PLANT_SIMULATED = 16
    STALE_CYCLE = 32
    PLANT_WATCHDOG_TRIPPED = 64
    PLANT_DAC_SATURATED = 128
    MEMORY_LOCKED = 256
    HOLD_SETTLED = 512
    MOTOR_WARM = 1024


class FaultBits:
    STALE_SAMPLES = 1
    NON_FINITE = 2
    CALIBRATION = 4
    MOTOR_HOT = 8
    FORCE = 16
    WORKSPACE = 32
    SPEED = 64
    LEARNED_FORCE = 128
    PLANT_RESTARTED = 256
    PLANT_PERIOD = 512
    DAEMON_STALLED = 1024
    DAEMON_RESTARTED = 2048
