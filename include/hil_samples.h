/* hil_samples.h: the samples of a hil run, as `hil ipc layout --c-header` prints them from
* the Rust types. Generated: do not edit. The header fields are flattened
* (`header_run_id` ...). Type names for iceoryx2 (IOX2_TYPE_NAME) are in each comment. */
#ifndef HIL_SAMPLES_H
#define HIL_SAMPLES_H

#include <assert.h>
#include <stddef.h>
#include <stdint.h>

#define HIL_FLAG_FINAL 1u
#define HIL_FLAG_DIVERGED 2u
#define HIL_FLAG_PREV_MISSED 4u
#define HIL_FLAG_FRESH 8u
#define HIL_FLAG_HELD 16u
#define HIL_FLAG_COMMAND_RECEIVED 32u

/* StatLine: type name "ipc::samples::StatLine" */
typedef struct hil_StatLine {
    uint32_t measurement;
    uint32_t reserved;
    uint64_t count;
    uint64_t p50;
    uint64_t p99;
    uint64_t p999;
    uint64_t max;
    uint64_t total_count;
    uint64_t total_p99;
    uint64_t total_max;
} hil_StatLine;
static_assert(sizeof(hil_StatLine) == 72, "hil_StatLine size");
static_assert(_Alignof(hil_StatLine) == 8, "hil_StatLine alignment");
static_assert(offsetof(hil_StatLine, measurement) == 0, "hil_StatLine.measurement");
static_assert(offsetof(hil_StatLine, reserved) == 4, "hil_StatLine.reserved");
static_assert(offsetof(hil_StatLine, count) == 8, "hil_StatLine.count");
static_assert(offsetof(hil_StatLine, p50) == 16, "hil_StatLine.p50");
static_assert(offsetof(hil_StatLine, p99) == 24, "hil_StatLine.p99");
static_assert(offsetof(hil_StatLine, p999) == 32, "hil_StatLine.p999");
static_assert(offsetof(hil_StatLine, max) == 40, "hil_StatLine.max");
static_assert(offsetof(hil_StatLine, total_count) == 48, "hil_StatLine.total_count");
static_assert(offsetof(hil_StatLine, total_p99) == 56, "hil_StatLine.total_p99");
static_assert(offsetof(hil_StatLine, total_max) == 64, "hil_StatLine.total_max");

/* PlantState: type name "hil::PlantStateV1", service "hil/state", event "hil/state/evt" */
typedef struct hil_PlantState {
    uint64_t header_run_id;
    uint64_t header_frame;
    double header_sim_time_s;
    uint64_t header_publish_ns;
    double state[13];
    double effectiveness[3];
    double applied_prev[4];
    uint64_t turnaround_prev_ns;
    uint64_t hop_in_prev_ns;
    uint64_t compute_prev_ns;
    uint64_t wake_late_ns;
    uint32_t flags;
    uint32_t misses;
    uint32_t late_discarded;
    uint32_t rejected;
} hil_PlantState;
static_assert(sizeof(hil_PlantState) == 240, "hil_PlantState size");
static_assert(_Alignof(hil_PlantState) == 8, "hil_PlantState alignment");
static_assert(offsetof(hil_PlantState, header_run_id) == 0, "hil_PlantState.header.run_id");
static_assert(offsetof(hil_PlantState, header_frame) == 8, "hil_PlantState.header.frame");
static_assert(offsetof(hil_PlantState, header_sim_time_s) == 16, "hil_PlantState.header.sim_time_s");
static_assert(offsetof(hil_PlantState, header_publish_ns) == 24, "hil_PlantState.header.publish_ns");
static_assert(offsetof(hil_PlantState, state) == 32, "hil_PlantState.state");
static_assert(offsetof(hil_PlantState, effectiveness) == 136, "hil_PlantState.effectiveness");
static_assert(offsetof(hil_PlantState, applied_prev) == 160, "hil_PlantState.applied_prev");
static_assert(offsetof(hil_PlantState, turnaround_prev_ns) == 192, "hil_PlantState.turnaround_prev_ns");
static_assert(offsetof(hil_PlantState, hop_in_prev_ns) == 200, "hil_PlantState.hop_in_prev_ns");
static_assert(offsetof(hil_PlantState, compute_prev_ns) == 208, "hil_PlantState.compute_prev_ns");
static_assert(offsetof(hil_PlantState, wake_late_ns) == 216, "hil_PlantState.wake_late_ns");
static_assert(offsetof(hil_PlantState, flags) == 224, "hil_PlantState.flags");
static_assert(offsetof(hil_PlantState, misses) == 228, "hil_PlantState.misses");
static_assert(offsetof(hil_PlantState, late_discarded) == 232, "hil_PlantState.late_discarded");
static_assert(offsetof(hil_PlantState, rejected) == 236, "hil_PlantState.rejected");

/* Measurement: type name "hil::MeasurementV1", service "hil/measurement", event "hil/measurement/evt" */
typedef struct hil_Measurement {
    uint64_t header_run_id;
    uint64_t header_frame;
    double header_sim_time_s;
    uint64_t header_publish_ns;
    double measured[13];
    uint64_t hop_in_ns;
    uint64_t compute_ns;
    uint32_t flags;
    uint32_t rejected;
} hil_Measurement;
static_assert(sizeof(hil_Measurement) == 160, "hil_Measurement size");
static_assert(_Alignof(hil_Measurement) == 8, "hil_Measurement alignment");
static_assert(offsetof(hil_Measurement, header_run_id) == 0, "hil_Measurement.header.run_id");
static_assert(offsetof(hil_Measurement, header_frame) == 8, "hil_Measurement.header.frame");
static_assert(offsetof(hil_Measurement, header_sim_time_s) == 16, "hil_Measurement.header.sim_time_s");
static_assert(offsetof(hil_Measurement, header_publish_ns) == 24, "hil_Measurement.header.publish_ns");
static_assert(offsetof(hil_Measurement, measured) == 32, "hil_Measurement.measured");
static_assert(offsetof(hil_Measurement, hop_in_ns) == 136, "hil_Measurement.hop_in_ns");
static_assert(offsetof(hil_Measurement, compute_ns) == 144, "hil_Measurement.compute_ns");
static_assert(offsetof(hil_Measurement, flags) == 152, "hil_Measurement.flags");
static_assert(offsetof(hil_Measurement, rejected) == 156, "hil_Measurement.rejected");

/* Command: type name "hil::CommandV2", service "hil/command", event "hil/command/evt" */
typedef struct hil_Command {
    uint64_t header_run_id;
    uint64_t header_frame;
    double header_sim_time_s;
    uint64_t header_publish_ns;
    double command[4];
    double reference_rad[3];
    double virtual_rates_rad_s[3];
    double nn1_output[3];
    double nn2_output[3];
    double eps1[3];
    double eps2[3];
    double nn_norms[4];
    double condition[2];
    double nominal1[3];
    double prediction1[3];
    double nominal2[3];
    double prediction2[3];
    double hidden_sd_units[2];
    double hidden_sd_steps[2];
    double weight_change[4];
    double effectiveness[3];
    uint64_t hop_in_ns;
    uint64_t compute_ns;
    uint32_t flags;
    uint32_t saturated;
    uint32_t rejected;
    uint32_t reserved;
} hil_Command;
static_assert(sizeof(hil_Command) == 472, "hil_Command size");
static_assert(_Alignof(hil_Command) == 8, "hil_Command alignment");
static_assert(offsetof(hil_Command, header_run_id) == 0, "hil_Command.header.run_id");
static_assert(offsetof(hil_Command, header_frame) == 8, "hil_Command.header.frame");
static_assert(offsetof(hil_Command, header_sim_time_s) == 16, "hil_Command.header.sim_time_s");
static_assert(offsetof(hil_Command, header_publish_ns) == 24, "hil_Command.header.publish_ns");
static_assert(offsetof(hil_Command, command) == 32, "hil_Command.command");
static_assert(offsetof(hil_Command, reference_rad) == 64, "hil_Command.reference_rad");
static_assert(offsetof(hil_Command, virtual_rates_rad_s) == 88, "hil_Command.virtual_rates_rad_s");
static_assert(offsetof(hil_Command, nn1_output) == 112, "hil_Command.nn1_output");
static_assert(offsetof(hil_Command, nn2_output) == 136, "hil_Command.nn2_output");
static_assert(offsetof(hil_Command, eps1) == 160, "hil_Command.eps1");
static_assert(offsetof(hil_Command, eps2) == 184, "hil_Command.eps2");
static_assert(offsetof(hil_Command, nn_norms) == 208, "hil_Command.nn_norms");
static_assert(offsetof(hil_Command, condition) == 240, "hil_Command.condition");
static_assert(offsetof(hil_Command, nominal1) == 256, "hil_Command.nominal1");
static_assert(offsetof(hil_Command, prediction1) == 280, "hil_Command.prediction1");
static_assert(offsetof(hil_Command, nominal2) == 304, "hil_Command.nominal2");
static_assert(offsetof(hil_Command, prediction2) == 328, "hil_Command.prediction2");
static_assert(offsetof(hil_Command, hidden_sd_units) == 352, "hil_Command.hidden_sd_units");
static_assert(offsetof(hil_Command, hidden_sd_steps) == 368, "hil_Command.hidden_sd_steps");
static_assert(offsetof(hil_Command, weight_change) == 384, "hil_Command.weight_change");
static_assert(offsetof(hil_Command, effectiveness) == 416, "hil_Command.effectiveness");
static_assert(offsetof(hil_Command, hop_in_ns) == 440, "hil_Command.hop_in_ns");
static_assert(offsetof(hil_Command, compute_ns) == 448, "hil_Command.compute_ns");
static_assert(offsetof(hil_Command, flags) == 456, "hil_Command.flags");
static_assert(offsetof(hil_Command, saturated) == 460, "hil_Command.saturated");
static_assert(offsetof(hil_Command, rejected) == 464, "hil_Command.rejected");
static_assert(offsetof(hil_Command, reserved) == 468, "hil_Command.reserved");

/* Surfaces: type name "hil::SurfacesV1", service "hil/surfaces", event "hil/surfaces/evt" */
typedef struct hil_Surfaces {
    uint64_t header_run_id;
    uint64_t header_frame;
    double header_sim_time_s;
    uint64_t header_publish_ns;
    double positions[4];
    uint64_t hop_in_ns;
    uint64_t compute_ns;
    uint32_t flags;
    uint32_t rejected;
} hil_Surfaces;
static_assert(sizeof(hil_Surfaces) == 88, "hil_Surfaces size");
static_assert(_Alignof(hil_Surfaces) == 8, "hil_Surfaces alignment");
static_assert(offsetof(hil_Surfaces, header_run_id) == 0, "hil_Surfaces.header.run_id");
static_assert(offsetof(hil_Surfaces, header_frame) == 8, "hil_Surfaces.header.frame");
static_assert(offsetof(hil_Surfaces, header_sim_time_s) == 16, "hil_Surfaces.header.sim_time_s");
static_assert(offsetof(hil_Surfaces, header_publish_ns) == 24, "hil_Surfaces.header.publish_ns");
static_assert(offsetof(hil_Surfaces, positions) == 32, "hil_Surfaces.positions");
static_assert(offsetof(hil_Surfaces, hop_in_ns) == 64, "hil_Surfaces.hop_in_ns");
static_assert(offsetof(hil_Surfaces, compute_ns) == 72, "hil_Surfaces.compute_ns");
static_assert(offsetof(hil_Surfaces, flags) == 80, "hil_Surfaces.flags");
static_assert(offsetof(hil_Surfaces, rejected) == 84, "hil_Surfaces.rejected");

/* RunControl: type name "hil::RunControlV1", service "hil/control", event "hil/control/evt" */
typedef struct hil_RunControl {
    uint64_t run_id;
    uint32_t command;
    uint32_t reserved;
    uint64_t t0_ns;
} hil_RunControl;
static_assert(sizeof(hil_RunControl) == 24, "hil_RunControl size");
static_assert(_Alignof(hil_RunControl) == 8, "hil_RunControl alignment");
static_assert(offsetof(hil_RunControl, run_id) == 0, "hil_RunControl.run_id");
static_assert(offsetof(hil_RunControl, command) == 8, "hil_RunControl.command");
static_assert(offsetof(hil_RunControl, reserved) == 12, "hil_RunControl.reserved");
static_assert(offsetof(hil_RunControl, t0_ns) == 16, "hil_RunControl.t0_ns");

/* ProcessStats: type name "hil::ProcessStatsV1", service "hil/stats", event "hil/stats/evt" */
typedef struct hil_ProcessStats {
    uint64_t header_run_id;
    uint64_t header_frame;
    double header_sim_time_s;
    uint64_t header_publish_ns;
    uint32_t process;
    uint32_t flags;
    uint64_t frames;
    uint64_t interval_ns;
    uint64_t misses;
    uint64_t late_discarded;
    uint64_t rejected;
    hil_StatLine lines[4];
} hil_ProcessStats;
static_assert(sizeof(hil_ProcessStats) == 368, "hil_ProcessStats size");
static_assert(_Alignof(hil_ProcessStats) == 8, "hil_ProcessStats alignment");
static_assert(offsetof(hil_ProcessStats, header_run_id) == 0, "hil_ProcessStats.header.run_id");
static_assert(offsetof(hil_ProcessStats, header_frame) == 8, "hil_ProcessStats.header.frame");
static_assert(offsetof(hil_ProcessStats, header_sim_time_s) == 16, "hil_ProcessStats.header.sim_time_s");
static_assert(offsetof(hil_ProcessStats, header_publish_ns) == 24, "hil_ProcessStats.header.publish_ns");
static_assert(offsetof(hil_ProcessStats, process) == 32, "hil_ProcessStats.process");
static_assert(offsetof(hil_ProcessStats, flags) == 36, "hil_ProcessStats.flags");
static_assert(offsetof(hil_ProcessStats, frames) == 40, "hil_ProcessStats.frames");
static_assert(offsetof(hil_ProcessStats, interval_ns) == 48, "hil_ProcessStats.interval_ns");
static_assert(offsetof(hil_ProcessStats, misses) == 56, "hil_ProcessStats.misses");
static_assert(offsetof(hil_ProcessStats, late_discarded) == 64, "hil_ProcessStats.late_discarded");
static_assert(offsetof(hil_ProcessStats, rejected) == 72, "hil_ProcessStats.rejected");
static_assert(offsetof(hil_ProcessStats, lines) == 80, "hil_ProcessStats.lines");

/* LinkTiming: type name "hil::LinkTimingV1", service "hil/link", event "hil/link/evt" */
typedef struct hil_LinkTiming {
    uint64_t header_run_id;
    uint64_t header_frame;
    double header_sim_time_s;
    uint64_t header_publish_ns;
    uint64_t rtt_ns;
    uint64_t far_ns;
    uint64_t far_hop_in_ns;
    uint64_t far_compute_ns;
    uint64_t far_hop_out_ns;
    uint64_t hop_sensor_link_ns;
    uint64_t sent;
    uint64_t received;
    uint64_t gaps;
    uint32_t flags;
    uint32_t reserved;
} hil_LinkTiming;
static_assert(sizeof(hil_LinkTiming) == 112, "hil_LinkTiming size");
static_assert(_Alignof(hil_LinkTiming) == 8, "hil_LinkTiming alignment");
static_assert(offsetof(hil_LinkTiming, header_run_id) == 0, "hil_LinkTiming.header.run_id");
static_assert(offsetof(hil_LinkTiming, header_frame) == 8, "hil_LinkTiming.header.frame");
static_assert(offsetof(hil_LinkTiming, header_sim_time_s) == 16, "hil_LinkTiming.header.sim_time_s");
static_assert(offsetof(hil_LinkTiming, header_publish_ns) == 24, "hil_LinkTiming.header.publish_ns");
static_assert(offsetof(hil_LinkTiming, rtt_ns) == 32, "hil_LinkTiming.rtt_ns");
static_assert(offsetof(hil_LinkTiming, far_ns) == 40, "hil_LinkTiming.far_ns");
static_assert(offsetof(hil_LinkTiming, far_hop_in_ns) == 48, "hil_LinkTiming.far_hop_in_ns");
static_assert(offsetof(hil_LinkTiming, far_compute_ns) == 56, "hil_LinkTiming.far_compute_ns");
static_assert(offsetof(hil_LinkTiming, far_hop_out_ns) == 64, "hil_LinkTiming.far_hop_out_ns");
static_assert(offsetof(hil_LinkTiming, hop_sensor_link_ns) == 72, "hil_LinkTiming.hop_sensor_link_ns");
static_assert(offsetof(hil_LinkTiming, sent) == 80, "hil_LinkTiming.sent");
static_assert(offsetof(hil_LinkTiming, received) == 88, "hil_LinkTiming.received");
static_assert(offsetof(hil_LinkTiming, gaps) == 96, "hil_LinkTiming.gaps");
static_assert(offsetof(hil_LinkTiming, flags) == 104, "hil_LinkTiming.flags");
static_assert(offsetof(hil_LinkTiming, reserved) == 108, "hil_LinkTiming.reserved");

/* SimFrames: type name "hil::SimFramesV1", service "hil/sim_frames", event "hil/sim_frames/evt" */
typedef struct hil_SimFrames {
    uint64_t header_run_id;
    uint64_t header_frame;
    double header_sim_time_s;
    uint64_t header_publish_ns;
    uint32_t count;
    uint32_t flags;
    uint8_t has_command[32];
    hil_PlantState states[32];
    hil_Measurement measurements[32];
    hil_Command commands[32];
    hil_Surfaces surfaces[32];
} hil_SimFrames;
static_assert(sizeof(hil_SimFrames) == 30792, "hil_SimFrames size");
static_assert(_Alignof(hil_SimFrames) == 8, "hil_SimFrames alignment");
static_assert(offsetof(hil_SimFrames, header_run_id) == 0, "hil_SimFrames.header.run_id");
static_assert(offsetof(hil_SimFrames, header_frame) == 8, "hil_SimFrames.header.frame");
static_assert(offsetof(hil_SimFrames, header_sim_time_s) == 16, "hil_SimFrames.header.sim_time_s");
static_assert(offsetof(hil_SimFrames, header_publish_ns) == 24, "hil_SimFrames.header.publish_ns");
static_assert(offsetof(hil_SimFrames, count) == 32, "hil_SimFrames.count");
static_assert(offsetof(hil_SimFrames, flags) == 36, "hil_SimFrames.flags");
static_assert(offsetof(hil_SimFrames, has_command) == 40, "hil_SimFrames.has_command");
static_assert(offsetof(hil_SimFrames, states) == 72, "hil_SimFrames.states");
static_assert(offsetof(hil_SimFrames, measurements) == 7752, "hil_SimFrames.measurements");
static_assert(offsetof(hil_SimFrames, commands) == 12872, "hil_SimFrames.commands");
static_assert(offsetof(hil_SimFrames, surfaces) == 27976, "hil_SimFrames.surfaces");

#endif /* HIL_SAMPLES_H */
