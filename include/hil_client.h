/* hil_client.h: your controller in the loop of a `hil run --controller external`, from C
 * or C++. The library is libhil_client.so (crate hil-client, built by `cargo build
 * --release` into target/release/). Link:
 *
 *     cc -I include my_controller.c -L target/release -lhil_client \
 *        -Wl,-rpath,$PWD/target/release -o my_controller
 *
 * Every function returns 0 (hil_next: 1 for a measurement, 0 after the final one) or a
 * negative HIL_ERR_* code; hil_last_error() then says why (per thread). The contract
 * (units, limits, signs, the reference, the frame protocol) is docs/wire.md.
 *
 *     hil_session *s;
 *     if (hil_attach("out/case1/lockstep", "my-controller", &s) != 0) { puts(hil_last_error()); return 2; }
 *     hil_measurement m;
 *     while (hil_next(s, &m) == 1 && !m.is_final) {
 *         double u[4]; ... u from m.measured and m.reference_rad ...
 *         if (hil_send(s, m.frame, u) != 0) { puts(hil_last_error()); break; }
 *     }
 *     hil_close(s);
 */
#ifndef HIL_CLIENT_H
#define HIL_CLIENT_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define HIL_ERR_ARGUMENT (-1) /* a NULL pointer, or a string that is not UTF-8 */
#define HIL_ERR_ATTACH (-2)   /* no live run within the timeout, another version, iceoryx2 refused */
#define HIL_ERR_RUN_GONE (-3) /* the run went away before its final marker */
#define HIL_ERR_COMMAND (-4)  /* a channel not finite or outside its limits: nothing was sent */
#define HIL_ERR_IPC (-5)      /* the transport failed, or the run is over */
#define HIL_ERR_PANIC (-6)    /* a bug in the library (the message says where) */

/* State indices of hil_measurement.measured (model order; ft/s, rad, rad/s, ft, percent). */
enum {
    HIL_VT = 0, HIL_ALPHA = 1, HIL_BETA = 2, HIL_PHI = 3, HIL_THETA = 4, HIL_PSI = 5,
    HIL_P = 6, HIL_Q = 7, HIL_R = 8, HIL_NORTH = 9, HIL_EAST = 10, HIL_ALTITUDE = 11,
    HIL_POWER = 12
};

/* Command channels: [throttle 0..1, elevator deg, aileron deg, rudder deg]. A positive
 * elevator pitches nose-down, a positive aileron rolls left, a positive rudder yaws
 * nose-left (docs/wire.md; hil_limits gives the ranges). */
enum { HIL_THROTTLE = 0, HIL_ELEVATOR = 1, HIL_AILERON = 2, HIL_RUDDER = 3 };

typedef struct hil_session hil_session;

typedef struct hil_measurement {
    uint64_t frame;            /* base frame index k */
    double sim_time_s;         /* k times the base period */
    double measured[13];       /* the 13 measured states */
    double reference_rad[3];   /* the scenario's filtered reference [alpha, beta, phi] (NaN off controller frames) */
    double command_rad[3];     /* the scenario's raw command [alpha, beta, phi] */
    int32_t is_controller_frame; /* 1: a command is expected for this frame */
    int32_t is_final;          /* 1: the run's last sample; it was forwarded, the run is over */
    uint64_t publish_ns;       /* the sensor's CLOCK_MONOTONIC publish time */
    uint64_t recv_ns;          /* this session's receive time (same clock) */
} hil_measurement;

#if defined(__cplusplus)
static_assert(sizeof(hil_measurement) == 192, "hil_measurement layout");
#elif defined(__STDC_VERSION__) && __STDC_VERSION__ >= 201112L
_Static_assert(sizeof(hil_measurement) == 192, "hil_measurement layout");
#endif

/* Attach to the run writing into run_dir as node `name` (its name in the run's summary),
 * waiting up to 30 s (hil_attach) or timeout_s for a live run. */
int hil_attach(const char *run_dir, const char *name, hil_session **out);
int hil_attach_timeout(const char *run_dir, const char *name, double timeout_s, hil_session **out);

/* The next measurement of a controller frame, or the final marker (is_final = 1): returns
 * 1; 0 once the final one was returned; < 0 on error. */
int hil_next(hil_session *s, hil_measurement *out);

/* Send the command for controller frame `frame`: 4 doubles, each finite and within its
 * limits, or HIL_ERR_COMMAND names the channel and nothing is sent. */
int hil_send(hil_session *s, uint64_t frame, const double command[4]);

/* The channels' limits (min[4], max[4]), the trim command (out[4]), the controller period. */
int hil_limits(const hil_session *s, double min[4], double max[4]);
int hil_trim_control(const hil_session *s, double out[4]);
double hil_controller_period_s(const hil_session *s);

/* Leave the run and free the session (NULL is ignored). */
void hil_close(hil_session *s);

/* Why the calling thread's last call failed ("" if none). */
const char *hil_last_error(void);

#ifdef __cplusplus
}
#endif

#endif /* HIL_CLIENT_H */
