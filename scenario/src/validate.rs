//! Range and consistency checks, run once at load.

use crate::controller::*;
use crate::pipeline::*;
use crate::schema::*;

/// A field whose value is not allowed, with what is.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("field `{path}` = {value}: {allowed}")]
pub struct FieldError {
    /// Dotted field path, e.g. `controller.k1[0]`.
    pub path: String,
    /// The value as written (or its summary).
    pub value: String,
    /// What is allowed, e.g. "allowed range (-1, 1)".
    pub allowed: String,
}

type R = Result<(), FieldError>;

fn err(path: impl Into<String>, value: impl ToString, allowed: impl Into<String>) -> FieldError {
    FieldError {
        path: path.into(),
        value: value.to_string(),
        allowed: allowed.into(),
    }
}

/// An interval with open or closed ends.
#[derive(Clone, Copy)]
struct Range {
    lo: f64,
    lo_open: bool,
    hi: f64,
    hi_open: bool,
}

const fn closed(lo: f64, hi: f64) -> Range {
    Range {
        lo,
        lo_open: false,
        hi,
        hi_open: false,
    }
}
const fn open(lo: f64, hi: f64) -> Range {
    Range {
        lo,
        lo_open: true,
        hi,
        hi_open: true,
    }
}
const fn left_open(lo: f64, hi: f64) -> Range {
    Range {
        lo,
        lo_open: true,
        hi,
        hi_open: false,
    }
}

impl Range {
    fn contains(&self, x: f64) -> bool {
        let lo_ok = if self.lo_open {
            x > self.lo
        } else {
            x >= self.lo
        };
        let hi_ok = if self.hi_open {
            x < self.hi
        } else {
            x <= self.hi
        };
        lo_ok && hi_ok
    }
    fn describe(&self) -> String {
        format!(
            "allowed range {}{}, {}{}",
            if self.lo_open { "(" } else { "[" },
            self.lo,
            self.hi,
            if self.hi_open { ")" } else { "]" }
        )
    }
}

fn num(path: &str, x: f64, r: Range) -> R {
    if !x.is_finite() {
        return Err(err(
            path,
            x,
            format!("must be a finite number, {}", r.describe()),
        ));
    }
    if !r.contains(x) {
        return Err(err(path, x, r.describe()));
    }
    Ok(())
}

/// `x` must be `k * step` for a whole `k >= k_min`.
fn whole_multiple(path: &str, x: f64, step: f64, what: &str, k_min: u64) -> R {
    let k = x / step;
    if (k - k.round()).abs() > 1e-6 || k.round() < k_min as f64 {
        return Err(err(
            path,
            x,
            format!(
                "must be a whole number of {what} ({step} s each){}",
                if k_min > 0 {
                    format!(", at least {k_min}")
                } else {
                    String::new()
                }
            ),
        ));
    }
    Ok(())
}

impl Scenario {
    /// Check every value; the first violation is returned.
    pub fn validate(&self) -> R {
        if self.name.trim().is_empty() {
            return Err(err("name", "\"\"", "must not be empty"));
        }
        num("duration_s", self.duration_s, left_open(0.0, 3600.0))?;
        num(
            "flight.vt_ft_s",
            self.flight.vt_ft_s,
            left_open(0.0, 3000.0),
        )?;
        num(
            "flight.altitude_ft",
            self.flight.altitude_ft,
            closed(0.0, 50_000.0),
        )?;
        num("flight.xcg", self.flight.xcg, closed(0.0, 1.0))?;

        num(
            "rates.base_rate_hz",
            self.rates.base_rate_hz,
            closed(10.0, 100_000.0),
        )?;
        let dt = self.base_period_s();
        num(
            "rates.controller_period_s",
            self.rates.controller_period_s,
            left_open(0.0, 1.0),
        )?;
        whole_multiple(
            "rates.controller_period_s",
            self.rates.controller_period_s,
            dt,
            "base frames",
            1,
        )?;
        whole_multiple("duration_s", self.duration_s, dt, "base frames", 1)?;

        self.validate_manoeuvre()?;
        self.validate_damage()?;
        self.validate_model_error()?;
        self.validate_controller()?;
        self.validate_sensor()?;
        self.validate_actuator(dt)?;
        self.validate_envelope()?;
        num(
            "report.ame_c_min",
            self.report.ame_c_min,
            left_open(0.0, 10.0),
        )?;
        self.validate_pipeline(dt)
    }
    /// The commanded steps: in time order, each a value in range or the trim.
    fn validate_manoeuvre(&self) -> R {
        for (name, steps, range) in [
            ("alpha", &self.manoeuvre.alpha, closed(-10.0, 45.0)),
            ("beta", &self.manoeuvre.beta, closed(-30.0, 30.0)),
            ("phi", &self.manoeuvre.phi, closed(-180.0, 180.0)),
        ] {
            let mut last = f64::NEG_INFINITY;
            for (i, s) in steps.iter().enumerate() {
                let p = format!("manoeuvre.{name}[{i}]");
                // Steps after the end are allowed: a shortened run (--duration) never reaches them.
                num(&format!("{p}.at_s"), s.at_s, closed(0.0, 1e6))?;
                if s.at_s < last {
                    return Err(err(
                        format!("{p}.at_s"),
                        s.at_s,
                        format!("steps must be in time order (previous step at {last} s)"),
                    ));
                }
                last = s.at_s;
                match (s.deg, s.trim) {
                    (Some(d), false) => num(&format!("{p}.deg"), d, range)?,
                    (None, true) => {}
                    (Some(_), true) => {
                        return Err(err(
                            p,
                            "deg and trim",
                            "give either `deg` or `trim = true`, not both",
                        ));
                    }
                    (None, false) => {
                        return Err(err(p, "no value", "give `deg = <number>` or `trim = true`"));
                    }
                }
            }
        }
        Ok(())
    }

    /// The damage events: in time order, effectiveness in [0, 1].
    fn validate_damage(&self) -> R {
        let mut last = f64::NEG_INFINITY;
        for (i, d) in self.damage.iter().enumerate() {
            let p = format!("damage[{i}]");
            num(&format!("{p}.at_s"), d.at_s, closed(0.0, 1e6))?;
            if d.at_s < last {
                return Err(err(
                    format!("{p}.at_s"),
                    d.at_s,
                    format!("damage events must be in time order (previous at {last} s)"),
                ));
            }
            last = d.at_s;
            for (s, f) in [
                ("elevator", d.elevator),
                ("aileron", d.aileron),
                ("rudder", d.rudder),
            ] {
                if let Some(f) = f {
                    num(&format!("{p}.{s}"), f, closed(0.0, 1.0))?;
                }
            }
        }
        Ok(())
    }

    /// The nominal model's errors per coefficient.
    fn validate_model_error(&self) -> R {
        let e = &self.model_error;
        for (n, v) in [
            ("cx", e.cx),
            ("cy", e.cy),
            ("cz", e.cz),
            ("cl", e.cl),
            ("cm", e.cm),
            ("cn", e.cn),
            ("damping", e.damping),
            ("control", e.control),
        ] {
            num(&format!("model_error.{n}"), v, closed(-0.9, 2.0))?;
        }
        Ok(())
    }

    /// `controller.actuator_aware`, and what the actuator-aware laws do not combine with.
    fn validate_actuator_aware(&self) -> R {
        let c = &self.controller;
        let a = &c.actuator_aware;
        let p = "controller.actuator_aware";
        for (n, w, hi) in [
            ("slow_bandwidth_rad_s", a.slow_bandwidth_rad_s, 100.0),
            ("fast_bandwidth_rad_s", a.fast_bandwidth_rad_s, 1000.0),
        ] {
            for (i, v) in w.iter().enumerate() {
                num(&format!("{p}.{n}[{i}]"), *v, left_open(0.0, hi))?;
            }
        }
        let f = &a.rate_filter;
        for i in 0..3 {
            num(
                &format!("{p}.rate_filter.bandwidth_rad_s[{i}]"),
                f.bandwidth_rad_s[i],
                left_open(0.0, 1000.0),
            )?;
            num(
                &format!("{p}.rate_filter.limit_rad_s[{i}]"),
                f.limit_rad_s[i],
                left_open(0.0, 100.0),
            )?;
            num(
                &format!("{p}.rate_filter.accel_limit_rad_s2[{i}]"),
                f.accel_limit_rad_s2[i],
                left_open(0.0, 1000.0),
            )?;
        }
        num(
            &format!("{p}.actuator_lead"),
            a.actuator_lead,
            closed(0.0, 1.0),
        )?;
        num(
            &format!("{p}.lead_max_gain"),
            a.lead_max_gain,
            closed(1.0, 100.0),
        )?;
        for (i, v) in a.nn_bandwidth_rad_s.iter().enumerate() {
            num(
                &format!("{p}.nn_bandwidth_rad_s[{i}]"),
                *v,
                left_open(0.0, 1000.0),
            )?;
        }
        num(
            &format!("{p}.indi_filter.wn_rad_s"),
            a.indi_filter.wn_rad_s,
            left_open(0.0, 1000.0),
        )?;
        num(
            &format!("{p}.indi_filter.zeta"),
            a.indi_filter.zeta,
            left_open(0.0, 5.0),
        )?;
        let e = &a.indi_estimator;
        estimator(
            &format!("{p}.indi_estimator"),
            e.forgetting,
            e.initial_covariance,
            e.max_covariance_trace,
            e.effectiveness_range,
        )?;
        num(
            &format!("{p}.indi_estimator.loop_gain"),
            e.loop_gain,
            left_open(0.0, 1.0),
        )?;
        Ok(())
    }

    /// The law's gains, filters, delay compensation, input ranges and networks.
    fn validate_controller(&self) -> R {
        let c = &self.controller;
        for (n, k) in [("k1", c.k1), ("k2", c.k2)] {
            for (i, v) in k.iter().enumerate() {
                num(&format!("controller.{n}[{i}]"), *v, open(-1.0, 1.0))?;
            }
        }
        num("controller.kc", c.kc, closed(0.0, 10.0))?;
        num(
            "controller.condition_limit",
            c.condition_limit,
            left_open(1.0, 1e15),
        )?;
        for (n, f) in [
            ("alpha", c.filter.alpha),
            ("beta", c.filter.beta),
            ("phi", c.filter.phi),
        ] {
            let p = format!("controller.filter.{n}");
            num(&format!("{p}.wn_rad_s"), f.wn_rad_s, left_open(0.0, 100.0))?;
            num(&format!("{p}.zeta"), f.zeta, left_open(0.0, 5.0))?;
            num(&format!("{p}.wa_rad_s"), f.wa_rad_s, left_open(0.0, 1000.0))?;
        }
        match (c.law, &c.fmu) {
            (crate::Law::Fmu, None) => {
                return Err(err(
                    "controller.fmu.path",
                    "none",
                    "required with controller.law = \"fmu\" (hil run --controller fmu:PATH)",
                ));
            }
            (crate::Law::Fmu, Some(f)) if f.path.as_os_str().is_empty() => {
                return Err(err("controller.fmu.path", "\"\"", "the .fmu file"));
            }
            (l, Some(_)) if l != crate::Law::Fmu => {
                return Err(err(
                    "controller.fmu",
                    "set",
                    format!(
                        "only with controller.law = \"fmu\" (the law is \"{}\")",
                        l.name()
                    ),
                ));
            }
            _ => {}
        }
        if c.law == crate::Law::Fmu && self.pipeline.controller != crate::ControllerSlot::Builtin {
            return Err(err(
                "controller.law",
                "\"fmu\"",
                "the FMU is hosted in the controller process: pipeline.controller must be \"builtin\"",
            ));
        }
        self.validate_actuator_aware()?;
        let dc = &c.delay_compensation;
        num(
            "controller.delay_compensation.delay_s",
            dc.delay_s,
            closed(0.0, 1.0),
        )?;
        whole_multiple(
            "controller.delay_compensation.delay_s",
            dc.delay_s,
            self.rates.controller_period_s,
            "controller periods",
            0,
        )?;
        let fe = &c.delay_compensation.fast_estimator;
        estimator(
            "controller.delay_compensation.fast_estimator",
            fe.forgetting,
            fe.initial_covariance,
            fe.max_covariance_trace,
            fe.effectiveness_range,
        )?;
        num(
            "controller.input_range.angle_rad",
            c.input_range.angle_rad,
            left_open(0.0, 10.0),
        )?;
        num(
            "controller.input_range.rate_rad_s",
            c.input_range.rate_rad_s,
            left_open(0.0, 100.0),
        )?;
        network("controller.nn1", &c.nn1, 10)?;
        network("controller.nn2", &c.nn2, 16)?;
        Ok(())
    }

    /// The sensor's noise, bias, quantisation and covariance.
    fn validate_sensor(&self) -> R {
        let s = &self.sensor;
        for (i, name) in CHANNEL_NAMES.iter().enumerate() {
            num(
                &format!("sensor.noise_std.{name}"),
                s.noise_std.as_array()[i],
                closed(0.0, 1e6),
            )?;
            num(
                &format!("sensor.bias.{name}"),
                s.bias.as_array()[i],
                closed(-1e6, 1e6),
            )?;
            num(
                &format!("sensor.quantization.{name}"),
                s.quantization.as_array()[i],
                closed(0.0, 1e6),
            )?;
        }
        if let Some(cov) = &s.covariance {
            covariance(cov)?;
        }
        Ok(())
    }

    /// The actuators' delay and dynamics (delays in whole base frames of `dt`).
    fn validate_actuator(&self, dt: f64) -> R {
        let a = &self.actuator;
        num("actuator.delay_s", a.delay_s, closed(0.0, 1.0))?;
        whole_multiple("actuator.delay_s", a.delay_s, dt, "base frames", 0)?;
        for (n, d) in [
            ("elevator", a.elevator),
            ("aileron", a.aileron),
            ("rudder", a.rudder),
        ] {
            let p = format!("actuator.{n}");
            num(&format!("{p}.wn_rad_s"), d.wn_rad_s, left_open(0.0, 2000.0))?;
            num(&format!("{p}.zeta"), d.zeta, left_open(0.0, 10.0))?;
            num(
                &format!("{p}.input_gain"),
                d.input_gain,
                left_open(0.0, 100.0),
            )?;
            num(
                &format!("{p}.extra_delay_s"),
                d.extra_delay_s,
                closed(0.0, 1.0),
            )?;
            whole_multiple(
                &format!("{p}.extra_delay_s"),
                d.extra_delay_s,
                dt,
                "base frames",
                0,
            )?;
            if let Some(r) = d.rate_limit_deg_s {
                num(
                    &format!("{p}.rate_limit_deg_s"),
                    r,
                    left_open(0.0, 10_000.0),
                )?;
            }
        }
        Ok(())
    }

    /// The flight envelope, and the trim speed inside it.
    fn validate_envelope(&self) -> R {
        let v = &self.envelope;
        num("envelope.vt_min_ft_s", v.vt_min_ft_s, closed(1.0, 3000.0))?;
        num(
            "envelope.vt_max_ft_s",
            v.vt_max_ft_s,
            left_open(v.vt_min_ft_s, 5000.0),
        )?;
        num(
            "envelope.alpha_min_deg",
            v.alpha_min_deg,
            closed(-90.0, 0.0),
        )?;
        num("envelope.alpha_max_deg", v.alpha_max_deg, closed(0.0, 90.0))?;
        num(
            "envelope.beta_max_abs_deg",
            v.beta_max_abs_deg,
            left_open(0.0, 90.0),
        )?;
        num(
            "envelope.altitude_min_ft",
            v.altitude_min_ft,
            closed(-10_000.0, 50_000.0),
        )?;
        if !(v.vt_min_ft_s..=v.vt_max_ft_s).contains(&self.flight.vt_ft_s) {
            return Err(err(
                "flight.vt_ft_s",
                self.flight.vt_ft_s,
                format!(
                    "must lie inside the envelope [{}, {}] ft/s",
                    v.vt_min_ft_s, v.vt_max_ft_s
                ),
            ));
        }
        Ok(())
    }

    fn validate_pipeline(&self, dt: f64) -> R {
        let p = &self.pipeline;
        if p.wait == WaitStrategy::Poll && p.mode == Mode::Realtime {
            return Err(err(
                "pipeline.wait",
                "\"poll\"",
                "\"poll\" is allowed in lockstep only: polling SCHED_FIFO processes on a shared core starve each other",
            ));
        }
        if p.wait == WaitStrategy::Spin && p.mode == Mode::Realtime {
            return Err(err(
                "pipeline.wait",
                "\"spin\"",
                "\"spin\" is allowed in lockstep only: a spinning SCHED_FIFO process holds the core its producer needs",
            ));
        }
        if p.wait == WaitStrategy::Futex && p.controller != ControllerSlot::Builtin {
            return Err(err(
                "pipeline.wait",
                "\"futex\"",
                "\"futex\" needs the built-in controller: an external or remote controller sleeps on iceoryx2 events (use \"event\")",
            ));
        }
        num(
            "pipeline.spin_wait_us",
            p.spin_wait_us,
            left_open(0.0, 1000.0),
        )?;
        num("pipeline.speed", p.speed, closed(0.001, 100.0))?;
        if p.mode == Mode::Lockstep && p.speed != 1.0 {
            return Err(err(
                "pipeline.speed",
                p.speed,
                "1 in lockstep (it runs as fast as the chain does); a paced speed needs mode = \"realtime\"",
            ));
        }
        // The plant's budget fits in the wall-clock frame (the simulated one over the speed).
        let frame_us = dt * 1e6 / p.speed;
        let below_frame = Range {
            lo: 0.0,
            lo_open: false,
            hi: frame_us,
            hi_open: true,
        };
        num("pipeline.plant_budget_us", p.plant_budget_us, below_frame)?;
        num("pipeline.watchdog_s", p.watchdog_s, closed(0.01, 3600.0))?;
        num(
            "pipeline.connect_timeout_s",
            p.connect_timeout_s,
            closed(0.1, 600.0),
        )?;
        if p.abort_after_consecutive_misses == 0 {
            return Err(err(
                "pipeline.abort_after_consecutive_misses",
                0,
                "allowed range [1, 2^64)",
            ));
        }
        num(
            "pipeline.attach_timeout_s",
            p.attach_timeout_s,
            left_open(0.0, 3600.0),
        )?;
        let link = &p.link;
        let ep = LinkEndpoint::parse(&link.endpoint).map_err(|e| {
            err(
                "pipeline.link.endpoint",
                format!("{:?}", link.endpoint),
                e.to_string(),
            )
        })?;
        if p.controller == ControllerSlot::Remote && !ep.is_loopback() && !link.expose {
            return Err(err(
                "pipeline.link.endpoint",
                format!("{:?}", link.endpoint),
                "a loopback address (127.0.0.1, ::1, localhost) unless the link is exposed on \
                 purpose: anyone who reaches the port can join the run (set \
                 pipeline.link.expose = true, or pass --link-expose)",
            ));
        }
        if !(100..=60_000).contains(&link.lease_ms) {
            return Err(err(
                "pipeline.link.lease_ms",
                link.lease_ms,
                "allowed range [100, 60000] ms",
            ));
        }
        if let Some(t) = &link.tls
            && t.mutual
            && t.root_ca.is_none()
        {
            return Err(err(
                "pipeline.link.tls.root_ca",
                "(absent)",
                "a CA file: mutual TLS verifies the controller host's certificate with it",
            ));
        }
        let rt = &p.realtime;
        num("pipeline.realtime.spin_us", rt.spin_us, below_frame)?;
        if rt.timer_slack_ns == 0 {
            return Err(err(
                "pipeline.realtime.timer_slack_ns",
                0,
                "allowed range [1, 2^64) ns (0 would restore the default slack)",
            ));
        }
        for process in Process::CHAIN.into_iter().chain([Process::Link]) {
            let name = process.name();
            if let Some(prio) = rt.fifo_priority.get(process)
                && !(1..=99).contains(&prio)
            {
                return Err(err(
                    format!("pipeline.realtime.fifo_priority.{name}"),
                    prio,
                    "allowed range [1, 99]",
                ));
            }
            if let Some(core) = rt.cores.get(process)
                && core > 1023
            {
                return Err(err(
                    format!("pipeline.realtime.cores.{name}"),
                    core,
                    "allowed range [0, 1023]",
                ));
            }
        }
        Ok(())
    }
}

/// An effectiveness estimator's settings under `p` (the delay compensation's and INDI's).
fn estimator(p: &str, forgetting: f64, p0: f64, pmax: f64, range: [f64; 2]) -> R {
    num(&format!("{p}.forgetting"), forgetting, left_open(0.9, 1.0))?;
    num(&format!("{p}.initial_covariance"), p0, left_open(0.0, 1e6))?;
    num(
        &format!("{p}.max_covariance_trace"),
        pmax,
        closed(6.0 * p0, 1e9),
    )?;
    let [lo, hi] = range;
    num(
        &format!("{p}.effectiveness_range[0]"),
        lo,
        left_open(0.0, 10.0),
    )?;
    num(
        &format!("{p}.effectiveness_range[1]"),
        hi,
        left_open(lo, 10.0),
    )
}

fn network(p: &str, n: &NetworkSettings, inputs: usize) -> R {
    if !(1..=10_000).contains(&n.neurons) {
        return Err(err(
            format!("{p}.neurons"),
            n.neurons,
            "allowed range [1, 10000]",
        ));
    }
    if !n.input_scale.is_empty() && n.input_scale.len() != inputs {
        return Err(err(
            format!("{p}.input_scale"),
            format!("{} values", n.input_scale.len()),
            format!("expected {inputs} values (one per network input) or none"),
        ));
    }
    for (i, s) in n.input_scale.iter().enumerate() {
        num(&format!("{p}.input_scale[{i}]"), *s, left_open(0.0, 1e6))?;
    }
    num(&format!("{p}.gain_w"), n.gain_w, open(0.0, 2.0))?;
    num(&format!("{p}.gain_v"), n.gain_v, open(0.0, 2.0))?;
    num(&format!("{p}.offset_w"), n.offset_w, left_open(0.0, 1e6))?;
    num(&format!("{p}.offset_v"), n.offset_v, left_open(0.0, 1e6))?;
    num(
        &format!("{p}.leakage_w"),
        n.leakage_w,
        Range {
            lo: 0.0,
            lo_open: false,
            hi: 1.0,
            hi_open: true,
        },
    )?;
    num(
        &format!("{p}.leakage_v"),
        n.leakage_v,
        Range {
            lo: 0.0,
            lo_open: false,
            hi: 1.0,
            hi_open: true,
        },
    )?;
    num(
        &format!("{p}.init_v_range"),
        n.init_v_range,
        closed(0.0, 10.0),
    )?;
    num(
        &format!("{p}.init_w_range"),
        n.init_w_range,
        closed(0.0, 10.0),
    )?;
    num(
        &format!("{p}.output_lowpass"),
        n.output_lowpass,
        left_open(0.0, 1.0),
    )?;
    num(&format!("{p}.max_norm_w"), n.max_norm_w, closed(0.0, 1e9))?;
    num(&format!("{p}.max_norm_v"), n.max_norm_v, closed(0.0, 1e9))?;
    num(&format!("{p}.dead_zone"), n.dead_zone, closed(0.0, 1e3))?;
    if n.memory_points > 1000 {
        return Err(err(
            format!("{p}.memory_points"),
            n.memory_points,
            "allowed range [0, 1000]",
        ));
    }
    num(
        &format!("{p}.memory_gain"),
        n.memory_gain,
        closed(0.0, 10.0),
    )?;
    num(
        &format!("{p}.memory_min_distance"),
        n.memory_min_distance,
        closed(0.0, 100.0),
    )?;
    Ok(())
}

fn covariance(c: &Covariance) -> R {
    let n = c.channels.len();
    if n == 0 {
        return Err(err(
            "sensor.covariance.channels",
            "[]",
            "name at least one channel",
        ));
    }
    for (i, ch) in c.channels.iter().enumerate() {
        if !CHANNEL_NAMES.contains(&ch.as_str()) {
            return Err(err(
                format!("sensor.covariance.channels[{i}]"),
                format!("{ch:?}"),
                format!("one of {}", CHANNEL_NAMES.join(", ")),
            ));
        }
        if c.channels[..i].contains(ch) {
            return Err(err(
                format!("sensor.covariance.channels[{i}]"),
                format!("{ch:?}"),
                "listed twice",
            ));
        }
    }
    if c.matrix.len() != n || c.matrix.iter().any(|r| r.len() != n) {
        return Err(err(
            "sensor.covariance.matrix",
            format!("{} rows", c.matrix.len()),
            format!("must be {n} x {n} (one row and column per channel)"),
        ));
    }
    for i in 0..n {
        for j in 0..n {
            let v = c.matrix[i][j];
            num(
                &format!("sensor.covariance.matrix[{i}][{j}]"),
                v,
                closed(-1e12, 1e12),
            )?;
            if v != c.matrix[j][i] {
                return Err(err(
                    format!("sensor.covariance.matrix[{i}][{j}]"),
                    v,
                    format!(
                        "must equal matrix[{j}][{i}] = {} (symmetric)",
                        c.matrix[j][i]
                    ),
                ));
            }
        }
    }
    if crate::seeding::cholesky(&c.matrix).is_none() {
        return Err(err(
            "sensor.covariance.matrix",
            "not positive definite",
            "must be symmetric positive definite",
        ));
    }
    Ok(())
}
