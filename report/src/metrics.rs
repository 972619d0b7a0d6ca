//! What a run reports about the flight, computed the same way for `hil sim` and for the
//! process set: one [`FrameRecord`] per base frame goes in, a [`FlightSummary`] comes out.

pub use crate::flight::*;
use f16_model::{CONTROL_LIMITS, F16, RAD_TO_DEG, idx};
pub use frame::FrameRecord;
use frame::TrajectoryDigest;
use nominal::NominalModel;
use scenario::Scenario;

#[derive(Debug, Clone, Copy, Default)]
struct Rms {
    sum_sq: f64,
    n: u64,
}

impl Rms {
    fn add(&mut self, v: f64) {
        self.sum_sq += v * v;
        self.n += 1;
    }
    fn get(&self) -> Option<f64> {
        (self.n > 0).then(|| (self.sum_sq / self.n as f64).sqrt())
    }
}

/// The running average aerodynamic modelling error (`controller.md` section 7): at each
/// controller sample, the true coefficients (with damage) against the nominal model's, at
/// the actual state and surfaces. Its own type so the recorder can plot it over the run
/// without the rest of the figures.
pub struct AmeMeter {
    scenario: Scenario,
    truth: F16,
    nominal: NominalModel,
    dt_s: f64,
    c_min: f64,
    sum: [f64; 6],
    n: u64,
}

impl AmeMeter {
    /// The meter for a run of `scenario`; `throttle` is the trim throttle the controller
    /// holds.
    pub fn new(scenario: &Scenario, throttle: f64) -> Self {
        Self {
            scenario: scenario.clone(),
            truth: F16::new(scenario.model_options()),
            nominal: NominalModel::new(scenario, throttle),
            dt_s: scenario.base_period_s(),
            c_min: scenario.report.ame_c_min,
            sum: [0.0; 6],
            n: 0,
        }
    }

    /// Add frame `r` (a controller frame).
    pub fn push(&mut self, r: &FrameRecord) {
        let t_s = r.frame as f64 * self.dt_s;
        let adj = f16_model::AeroAdjust {
            effectiveness: self.scenario.effectiveness_at(t_s),
            ..f16_model::AeroAdjust::TRUE_AIRCRAFT
        };
        let ct = self
            .truth
            .coefficients(&r.state, &r.surfaces, &adj)
            .as_array();
        let cn = self.nominal.coefficients(&r.state, &r.surfaces);
        for i in 0..6 {
            self.sum[i] += (ct[i] - cn[i]).abs() / ct[i].abs().max(self.c_min);
        }
        self.n += 1;
    }

    /// Controller samples counted so far.
    pub fn steps(&self) -> u64 {
        self.n
    }

    /// AME so far `[CX, CY, CZ, Cl, Cm, Cn]` [percent].
    pub fn percent(&self) -> [f64; 6] {
        let n = self.n.max(1) as f64;
        self.sum.map(|v| 100.0 * v / n)
    }
}

/// Accumulates [`FrameRecord`]s into a [`FlightSummary`]. Allocation-free per frame.
pub struct FlightMetrics {
    ame: AmeMeter,
    damage_s: Option<f64>,
    dt_s: f64,
    period_s: f64,
    nn_enabled: bool,
    nn_mode: scenario::NnMode,
    digest: TrajectoryDigest,
    frames: u64,
    pre: [Rms; 3],
    post: [Rms; 3],
    max_err: [f64; 3],
    pos_rms: [Rms; 3],
    pos_max: [f64; 3],
    saturated: [u64; 3],
    rate_rms: [Rms; 3],
    last_cmd: Option<[f64; 3]>,
    /// The positions of the frame before, for the surfaces' rates.
    last_pos: Option<[f64; 3]>,
    /// Rate limits in force [deg/s] (dynamics on and a limit set), and the one each
    /// command rate is compared with.
    rate_limit: [Option<f64>; 3],
    reference_rate_limit: [f64; 3],
    rate_limited: [u64; 3],
    oscillation: [crate::oscillation::Detector; 3],
    norm_max: [f64; 4],
    norm_last: [f64; 4],
    held: u64,
    condition_max: [f64; 2],
    theta_max_deg: f64,
    estimating: bool,
    effectiveness: [f64; 3],
    slot: scenario::ControllerSlot,
    /// A controller FMU's name (`controller.law = "fmu"`: not one of this project's laws).
    fmu: Option<String>,
    /// The previous controller step's output, for the residual of the next.
    prev: Option<frame::ControlOutput>,
    r2: [R2; 2],
    /// Per network: its squared errors, the last-step predictor's, and the last target.
    skill: [(f64, f64, Option<[f64; 3]>); 2],
    sd_units_sum: [f64; 2],
    last_instruments: Option<frame::ControlOutput>,
}

/// Accumulates `R^2 = 1 - SSE / SST` of a 3-vector output against its target.
#[derive(Debug, Clone, Copy, Default)]
struct R2 {
    n: u64,
    sse: f64,
    sum: [f64; 3],
    sum_sq: [f64; 3],
}

impl R2 {
    fn add(&mut self, target: [f64; 3], output: [f64; 3]) {
        self.n += 1;
        for i in 0..3 {
            let e = target[i] - output[i];
            self.sse += e * e;
            self.sum[i] += target[i];
            self.sum_sq[i] += target[i] * target[i];
        }
    }

    fn get(&self) -> Option<f64> {
        let n = self.n as f64;
        let sst: f64 = (0..3)
            .map(|i| self.sum_sq[i] - self.sum[i] * self.sum[i] / n)
            .sum();
        (self.n > 1 && sst > 0.0).then(|| 1.0 - self.sse / sst)
    }
}

/// The rate limit of each surface that the actuators apply [deg/s]: none with ideal
/// actuators, or where none is configured.
pub fn rate_limits_in_force(s: &Scenario) -> [Option<f64>; 3] {
    let a = &s.actuator;
    a.surfaces()
        .map(|d| d.rate_limit_deg_s.filter(|_| a.dynamics))
}

/// The rate limit each surface's command rate is compared with [deg/s]: the one in force,
/// or the F-16's (60 / 80 / 120 deg/s) where none is ([`SurfaceUse::rms_rate_over_limit`]).
pub fn reference_rate_limits(s: &Scenario) -> [f64; 3] {
    let f16 = scenario::ActuatorPreset::F16.surfaces();
    let own = rate_limits_in_force(s);
    [0, 1, 2].map(|i| own[i].or(f16[i].rate_limit_deg_s).unwrap_or(f64::INFINITY))
}

impl FlightMetrics {
    /// Metrics for a run of `scenario`; `throttle` is the trim throttle the controller holds.
    pub fn new(scenario: &Scenario, throttle: f64) -> Self {
        Self {
            ame: AmeMeter::new(scenario, throttle),
            damage_s: scenario.first_damage_s(),
            dt_s: scenario.base_period_s(),
            period_s: scenario.rates.controller_period_s,
            nn_enabled: scenario.controller.nn != scenario::NnMode::Off,
            nn_mode: scenario.controller.nn,
            digest: TrajectoryDigest::new(),
            frames: 0,
            pre: Default::default(),
            post: Default::default(),
            max_err: [0.0; 3],
            pos_rms: Default::default(),
            pos_max: [0.0; 3],
            saturated: [0; 3],
            rate_rms: Default::default(),
            last_cmd: None,
            last_pos: None,
            rate_limit: rate_limits_in_force(scenario),
            reference_rate_limit: reference_rate_limits(scenario),
            rate_limited: [0; 3],
            oscillation: std::array::from_fn(|_| {
                crate::oscillation::Detector::new(
                    scenario.base_period_s(),
                    scenario.decimation() as usize,
                )
            }),
            norm_max: [0.0; 4],
            norm_last: [0.0; 4],
            held: 0,
            condition_max: [0.0; 2],
            theta_max_deg: f64::NEG_INFINITY,
            estimating: scenario.estimates_effectiveness(),
            effectiveness: [1.0; 3],
            slot: scenario.pipeline.controller,
            fmu: (scenario.controller.law == scenario::Law::Fmu).then(|| {
                scenario
                    .controller
                    .fmu
                    .as_ref()
                    .and_then(|f| f.path.file_stem())
                    .map_or_else(|| "fmu".into(), |n| n.to_string_lossy().into_owned())
            }),
            prev: None,
            r2: [R2::default(); 2],
            skill: [(0.0, 0.0, None); 2],
            sd_units_sum: [0.0; 2],
            last_instruments: None,
        }
    }

    /// Add frame k (frames must arrive in order, each once).
    pub fn push(&mut self, r: &FrameRecord) {
        self.digest.push(&r.state);
        self.theta_max_deg = self.theta_max_deg.max(r.state[idx::THETA_RAD] * RAD_TO_DEG);
        self.frames += 1;
        let t_s = r.frame as f64 * self.dt_s;
        let pos = [
            r.surfaces.elevator_deg,
            r.surfaces.aileron_deg,
            r.surfaces.rudder_deg,
        ];
        let lim = CONTROL_LIMITS.range;
        for i in 0..3 {
            self.pos_rms[i].add(pos[i]);
            self.pos_max[i] = self.pos_max[i].max(pos[i].abs());
            let (lo, hi) = lim[i + 1];
            if pos[i] <= lo + 1e-9 || pos[i] >= hi - 1e-9 {
                self.saturated[i] += 1;
            }
            if let (Some(last), Some(limit)) = (self.last_pos, self.rate_limit[i])
                && ((pos[i] - last[i]) / self.dt_s).abs() >= limit * (1.0 - 1e-6)
            {
                self.rate_limited[i] += 1;
            }
            self.oscillation[i].push(pos[i]);
        }
        self.last_pos = Some(pos);
        let Some(c) = &r.controller else { return };
        let x1 = [
            r.state[idx::ALPHA_RAD],
            r.state[idx::BETA_RAD],
            r.state[idx::PHI_RAD],
        ];
        let post = self.damage_s.is_some_and(|d| t_s >= d);
        for i in 0..3 {
            let e = (x1[i] - c.reference_rad[i]) * RAD_TO_DEG;
            if post {
                self.post[i].add(e);
            } else {
                self.pre[i].add(e);
            }
            self.max_err[i] = self.max_err[i].max(e.abs());
        }
        let cmd = [
            c.command.elevator_deg,
            c.command.aileron_deg,
            c.command.rudder_deg,
        ];
        if let Some(last) = self.last_cmd {
            for i in 0..3 {
                self.rate_rms[i].add((cmd[i] - last[i]) / self.period_s);
            }
        }
        self.last_cmd = Some(cmd);
        // AME at the controller's sampling instants.
        self.ame.push(r);
        for i in 0..4 {
            self.norm_max[i] = self.norm_max[i].max(c.nn_norms[i]);
        }
        self.norm_last = c.nn_norms;
        self.held += u64::from(c.held);
        for i in 0..2 {
            self.condition_max[i] = self.condition_max[i].max(c.condition[i]);
        }
        if self.estimating && !c.held {
            self.effectiveness = c.effectiveness;
        }
        self.networks(r, c);
    }

    /// The networks' instruments at controller step `c` of frame `r`.
    fn networks(&mut self, r: &FrameRecord, c: &frame::ControlOutput) {
        if !self.nn_enabled {
            return;
        }
        if let Some(p) = self.prev.filter(|p| !p.held)
            && !c.held
        {
            let x1 = [idx::ALPHA_RAD, idx::BETA_RAD, idx::PHI_RAD].map(|i| r.state[i]);
            let x2 = [idx::P_RAD_S, idx::Q_RAD_S, idx::R_RAD_S].map(|i| r.state[i]);
            let d1 = [0, 1, 2].map(|i| x1[i] - p.nominal1[i]);
            let o1 = [0, 1, 2].map(|i| p.prediction1[i] - p.nominal1[i]);
            self.r2[0].add(d1, o1);
            let d2 = [0, 1, 2].map(|i| x2[i] - c.virtual_rates_rad_s[i] - p.nominal2[i]);
            let o2 = [0, 1, 2].map(|i| p.prediction2[i] - p.nominal2[i]);
            self.r2[1].add(d2, o2);
            for (k, (d, o)) in [(d1, o1), (d2, o2)].into_iter().enumerate() {
                let sk = &mut self.skill[k];
                if let Some(last) = sk.2 {
                    sk.0 += (0..3).map(|i| (d[i] - o[i]).powi(2)).sum::<f64>();
                    sk.1 += (0..3).map(|i| (d[i] - last[i]).powi(2)).sum::<f64>();
                }
                sk.2 = Some(d);
            }
        } else {
            // A held step breaks the chain of targets the last-step predictor repeats.
            self.skill.iter_mut().for_each(|s| s.2 = None);
        }
        for i in 0..2 {
            self.sd_units_sum[i] += c.hidden_sd_units[i];
        }
        self.prev = Some(*c);
        self.last_instruments = Some(*c);
    }

    fn network_figures(&self, i: usize) -> NetworkFigures {
        let Some(c) = &self.last_instruments else {
            return NetworkFigures::default();
        };
        NetworkFigures {
            hidden_sd_steps: c.hidden_sd_steps[i],
            hidden_sd_units: self.sd_units_sum[i] / self.ame.steps().max(1) as f64,
            w_change_rel: c.weight_change[2 * i],
            v_change_rel: c.weight_change[2 * i + 1],
            residual_r2: self.r2[i].get(),
            residual_skill: {
                let (net, last, _) = self.skill[i];
                (last > 0.0).then(|| 1.0 - net / last)
            },
        }
    }

    /// The summary of everything pushed so far.
    pub fn finish(self) -> FlightSummary {
        let track = |i: usize| Tracking {
            rms_pre_deg: self.pre[i].get(),
            rms_post_deg: self.post[i].get(),
            max_deg: self.max_err[i],
        };
        let n = self.frames.max(1) as f64;
        let surf = |i: usize| SurfaceUse {
            max_abs_deg: self.pos_max[i],
            rms_deg: self.pos_rms[i].get().unwrap_or(0.0),
            saturated_fraction: self.saturated[i] as f64 / n,
            rms_rate_deg_s: self.rate_rms[i].get().unwrap_or(0.0),
            rate_limited_fraction: self.rate_limit[i].map(|_| self.rate_limited[i] as f64 / n),
            rms_rate_over_limit: self.rate_rms[i].get().unwrap_or(0.0)
                / self.reference_rate_limit[i],
            oscillation: self.oscillation[i].finish(),
        };
        let running = self.ame.percent();
        // An external controller or an FMU has neither the built-in law's networks nor
        // its model.
        let builtin = self.slot != scenario::ControllerSlot::External && self.fmu.is_none();
        let (nn1, nn2) = (self.network_figures(0), self.network_figures(1));
        let ame = |i: usize| running[i];
        FlightSummary {
            frames: self.frames,
            sim_time_s: self.frames as f64 * self.dt_s,
            trajectory_digest: self.digest.hex(),
            tracking: TrackingSet {
                alpha: track(0),
                beta: track(1),
                phi: track(2),
            },
            surfaces: SurfaceSet {
                elevator: surf(0),
                aileron: surf(1),
                rudder: surf(2),
            },
            ame: builtin.then_some(Ame {
                slow: AmeSlow {
                    CX: ame(0),
                    CY: ame(1),
                    CZ: ame(2),
                },
                fast: AmeFast {
                    Cl: ame(3),
                    Cm: ame(4),
                    Cn: ame(5),
                },
            }),
            nn: builtin.then_some(NnFigures {
                enabled: self.nn_enabled,
                mode: self.nn_mode,
                w1_norm_max: self.norm_max[0],
                v1_norm_max: self.norm_max[1],
                w2_norm_max: self.norm_max[2],
                v2_norm_max: self.norm_max[3],
                norms_final: self.norm_last,
                held_steps: self.held,
                nn1,
                nn2,
            }),
            controller: ControllerFigures {
                kind: self.slot,
                name: self.fmu.clone(),
                condition_max_g1: builtin.then_some(self.condition_max[0]),
                condition_max_g2: builtin.then_some(self.condition_max[1]),
                held_steps: builtin.then_some(self.held),
                theta_max_deg: (self.frames > 0).then_some(self.theta_max_deg),
                fast_estimator: (builtin && self.estimating).then(|| EstimatorFigures {
                    elevator_effectiveness_final: self.effectiveness[0],
                    aileron_effectiveness_final: self.effectiveness[1],
                    rudder_effectiveness_final: self.effectiveness[2],
                }),
            },
        }
    }
}
