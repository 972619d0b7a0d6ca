//! The dominant oscillation of a surface: what a limit cycle looks like from outside.
//!
//! The position is averaged over each controller period (a boxcar: the anti-alias filter
//! of the decimation to 100 Hz at T = 10 ms), then cut into windows of [`WINDOW_S`]
//! starting every [`HOP_S`]. Each window is detrended (least-squares line) and weighted by
//! a Hann window, and its spectrum is evaluated between [`F_MIN_HZ`] and the Nyquist
//! frequency (or [`F_MAX_HZ`]); its largest local maximum (a peak above both neighbours,
//! the bin below the band included) gives that window's frequency and amplitude (the amplitude of
//! the sine that would give the peak). The run's oscillation is the window with the
//! largest amplitude; it is a limit cycle when windows in a row have an amplitude of at
//! least [`LIMIT_CYCLE_DEG`] near the same frequency, at least [`LIMIT_CYCLE_WINDOWS`] of
//! them and their starts spanning [`LIMIT_CYCLE_CYCLES`] periods.
//!
//! Measured on the shipped scenarios (`hil sim`): case1 with ideal actuators has no limit
//! cycle (its largest peak, the aileron's 6.4 deg at 2.5 Hz, is the roll manoeuvre's
//! pulse, in four windows); with the seed's actuators (`case1_act40`) the networks drive
//! every surface at 4-5 Hz, 22-29 deg.

use serde::{Deserialize, Serialize};

/// Window length [s]: 0.5 Hz resolution.
pub const WINDOW_S: f64 = 2.0;
/// Time between window starts [s].
pub const HOP_S: f64 = 0.5;
/// The band looked at starts here [Hz]: slower motion is the manoeuvre.
pub const F_MIN_HZ: f64 = 1.0;
/// The band ends here [Hz], or at the Nyquist frequency of the decimated position (50 Hz
/// at T = 10 ms) where that is lower.
pub const F_MAX_HZ: f64 = 50.0;
/// A limit cycle has at least this amplitude [deg]...
pub const LIMIT_CYCLE_DEG: f64 = 2.0;
/// ...in at least this many consecutive windows (their starts span 2 s: a short
/// transient, such as a manoeuvre's pulse, is inside at most four)...
pub const LIMIT_CYCLE_WINDOWS: usize = 5;
/// ...and for at least this many of its periods (window starts span them: a slow pulse
/// of a second or more is in more than five windows, a slow limit cycle in many)...
pub const LIMIT_CYCLE_CYCLES: f64 = 4.0;
/// ...within this many frequency bins of each other.
const SAME_FREQUENCY_BINS: usize = 2;

/// Consecutive windows a limit cycle at `f_hz` needs.
fn windows_needed(f_hz: f64) -> usize {
    let periods = (LIMIT_CYCLE_CYCLES / (f_hz * HOP_S)).ceil() as usize + 1;
    periods.max(LIMIT_CYCLE_WINDOWS)
}

/// The dominant oscillation of one surface's position.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Oscillation {
    /// Its frequency [Hz] (0 when the run was shorter than a window).
    pub frequency_hz: f64,
    /// Its amplitude [deg]: of the sine that gives the window's spectral peak.
    pub amplitude_deg: f64,
    /// Sustained above [`LIMIT_CYCLE_DEG`] over enough windows and periods.
    pub limit_cycle: bool,
}

/// One analysed window: what the recording shows of the detector as the run goes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WindowPeak {
    /// The window's largest peak in the band [Hz] (0 when it has none).
    pub frequency_hz: f64,
    /// Its amplitude [deg] (0 when it has none).
    pub amplitude_deg: f64,
    /// A limit cycle has been found, in this window or an earlier one.
    pub limit_cycle: bool,
}

/// Finds the dominant oscillation of a signal sampled every `dt_s`, as it arrives.
#[derive(Debug, Clone)]
pub struct Detector {
    dt_s: f64,
    /// The last window of the signal decimated (means over `per_sample` inputs), as a
    /// ring, and the samples so far: allocated once.
    ring: Vec<f64>,
    count: usize,
    /// The window in time order, for the analysis.
    scratch: Vec<f64>,
    per_sample: usize,
    acc: f64,
    acc_n: usize,
    window: usize,
    hop: usize,
    /// Hann weights, their sum, and the cosine and sine tables of the band's bins.
    hann: Vec<f64>,
    hann_sum: f64,
    bins: Vec<(f64, Vec<f64>, Vec<f64>)>,
    /// The last window's amplitude per bin, and the DFT index of the first.
    spectrum: Vec<f64>,
    first_bin: usize,
    best: Oscillation,
    /// The current run of consecutive windows above the limit-cycle amplitude near one
    /// frequency: its last peak bin, its length, and its lowest frequency [Hz].
    run: Option<(usize, usize, f64)>,
    limit_cycle: bool,
}

impl Detector {
    /// A detector for a signal sampled every `dt_s`, decimated by means of `per_sample`
    /// inputs (the base frames of a controller period).
    pub fn new(dt_s: f64, per_sample: usize) -> Self {
        let per_sample = per_sample.max(1);
        let ts = dt_s * per_sample as f64;
        let window = ((WINDOW_S / ts).round() as usize).max(8);
        let hop = ((HOP_S / ts).round() as usize).max(1);
        let hann: Vec<f64> = (0..window)
            .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / window as f64).cos())
            .collect();
        let hann_sum = hann.iter().sum();
        let df = 1.0 / (window as f64 * ts);
        let nyquist = 0.5 / ts;
        // Up to the Nyquist bin: a discrete loop's period-2 chatter (the command flipping
        // every controller step) sits there.
        let first_bin = (1..=window / 2)
            .find(|k| *k as f64 * df >= F_MIN_HZ - df - 1e-9)
            .unwrap_or(1);
        let bins: Vec<(f64, Vec<f64>, Vec<f64>)> = (first_bin..=window / 2)
            .map(|k| k as f64 * df)
            // One bin below the band too: a peak at its first bin is a peak against it.
            .filter(|f| *f >= F_MIN_HZ - df - 1e-9 && *f <= F_MAX_HZ.min(nyquist) + 1e-9)
            .map(|f| {
                let w = 2.0 * std::f64::consts::PI * f * ts;
                let cos = (0..window).map(|i| (w * i as f64).cos()).collect();
                let sin = (0..window).map(|i| (w * i as f64).sin()).collect();
                (f, cos, sin)
            })
            .collect();
        Self {
            dt_s,
            ring: vec![0.0; window],
            count: 0,
            scratch: vec![0.0; window],
            per_sample,
            acc: 0.0,
            acc_n: 0,
            window,
            hop,
            hann,
            hann_sum,
            spectrum: vec![0.0; bins.len()],
            first_bin,
            bins,
            best: Oscillation::default(),
            run: None,
            limit_cycle: false,
        }
    }

    /// The input's sampling period [s].
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// One more input sample; a window's peak when this sample completed one (every
    /// [`HOP_S`] once the first [`WINDOW_S`] are in).
    pub fn push(&mut self, v: f64) -> Option<WindowPeak> {
        self.acc += v;
        self.acc_n += 1;
        if self.acc_n < self.per_sample {
            return None;
        }
        self.ring[self.count % self.window] = self.acc / self.acc_n as f64;
        self.count += 1;
        self.acc = 0.0;
        self.acc_n = 0;
        if self.count >= self.window && (self.count - self.window).is_multiple_of(self.hop) {
            let first = self.count - self.window;
            for i in 0..self.window {
                self.scratch[i] = self.ring[(first + i) % self.window];
            }
            let (frequency_hz, amplitude_deg) = self.analyse().unwrap_or_default();
            return Some(WindowPeak {
                frequency_hz,
                amplitude_deg,
                limit_cycle: self.limit_cycle,
            });
        }
        None
    }

    /// The peak of the window in `scratch` (frequency, amplitude), if it has one.
    fn analyse(&mut self) -> Option<(f64, f64)> {
        let x = &self.scratch;
        // Least-squares line through the window, taken out.
        let n = self.window as f64;
        let mean_i = (n - 1.0) / 2.0;
        let mean_x = x.iter().sum::<f64>() / n;
        let (mut sxy, mut sxx) = (0.0, 0.0);
        for (i, v) in x.iter().enumerate() {
            let di = i as f64 - mean_i;
            sxy += di * (v - mean_x);
            sxx += di * di;
        }
        let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
        for (b, (_, cos, sin)) in self.bins.iter().enumerate() {
            let (mut re, mut im) = (0.0, 0.0);
            for i in 0..self.window {
                let d = (x[i] - mean_x - slope * (i as f64 - mean_i)) * self.hann[i];
                re += d * cos[i];
                im += d * sin[i];
            }
            // A sine of amplitude A gives a peak of A * sum(w) / 2; at the Nyquist bin, of
            // A * sum(w) (no mirror image).
            let mirror = if 2 * (b + self.first_bin) == self.window {
                1.0
            } else {
                2.0
            };
            self.spectrum[b] = mirror * (re * re + im * im).sqrt() / self.hann_sum;
        }
        // The largest local maximum in the band (the bin below it is a neighbour only): a
        // ramp left in the window leaks into the band as a falling spectrum, without one.
        let a = &self.spectrum;
        let mut peak = (0usize, 0.0f64);
        for b in 1..a.len() {
            let in_band = self.bins[b].0 >= F_MIN_HZ - 1e-9;
            // The band's last bin has no upper neighbour: above the one below is a peak.
            let above_next = a.get(b + 1).is_none_or(|n| a[b] > *n);
            if in_band && a[b] > a[b - 1] && above_next && a[b] > peak.1 {
                peak = (b, a[b]);
            }
        }
        let Some((f, _, _)) = self.bins.get(peak.0).filter(|_| peak.1 > 0.0) else {
            self.run = None;
            return None;
        };
        let f = *f;
        if peak.1 > self.best.amplitude_deg {
            self.best.frequency_hz = f;
            self.best.amplitude_deg = peak.1;
        }
        let continues = self
            .run
            .is_some_and(|(b, _, _)| b.abs_diff(peak.0) <= SAME_FREQUENCY_BINS);
        if peak.1 < LIMIT_CYCLE_DEG {
            self.run = None;
            return Some((f, peak.1));
        }
        let (bin, windows, lowest) = match self.run {
            Some((_, n, lo)) if continues => (peak.0, n + 1, lo.min(f)),
            _ => (peak.0, 1, f),
        };
        self.run = Some((bin, windows, lowest));
        self.limit_cycle |= windows >= windows_needed(lowest);
        Some((f, peak.1))
    }

    /// The dominant oscillation so far.
    pub fn finish(&self) -> Oscillation {
        Oscillation {
            limit_cycle: self.limit_cycle,
            ..self.best
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn detect(dt: f64, seconds: f64, f: impl Fn(f64) -> f64) -> Oscillation {
        let mut d = Detector::new(dt, 10);
        for k in 0..(seconds / dt) as usize {
            d.push(f(k as f64 * dt));
        }
        d.finish()
    }

    /// A 5 Hz sine of 3 deg on a ramp and an offset: found at 5 Hz with its amplitude, a
    /// limit cycle; the same at 1.5 deg is found and is not one.
    #[test]
    fn a_sine_is_found_with_its_frequency_and_amplitude() {
        let o = detect(1e-3, 6.0, |t| {
            2.0 + 0.3 * t + 3.0 * (2.0 * std::f64::consts::PI * 5.0 * t).sin()
        });
        assert!((o.frequency_hz - 5.0).abs() < 0.26, "{o:?}");
        // The boxcar over 10 ms takes sinc(0.05) = 0.4 % off at 5 Hz.
        assert!((o.amplitude_deg - 3.0).abs() < 0.1, "{o:?}");
        assert!(o.limit_cycle);
        let small = detect(1e-3, 6.0, |t| {
            1.5 * (2.0 * std::f64::consts::PI * 7.0 * t).sin()
        });
        assert!((small.frequency_hz - 7.0).abs() < 0.26, "{small:?}");
        assert!(!small.limit_cycle, "{small:?}");
    }

    /// A burst shorter than the windows a limit cycle needs is not one; steps and slow
    /// ramps (a manoeuvre) leave almost nothing in the band.
    #[test]
    fn bursts_and_manoeuvres_are_not_limit_cycles() {
        let burst = detect(1e-3, 8.0, |t| {
            if (3.0..3.4).contains(&t) {
                4.0 * (2.0 * std::f64::consts::PI * 5.0 * t).sin()
            } else {
                0.0
            }
        });
        assert!(!burst.limit_cycle, "{burst:?}");
        let manoeuvre = detect(1e-3, 15.0, |t| {
            let step = if (1.0..9.0).contains(&t) { -5.0 } else { 0.0 };
            let slow = 3.0 * (2.0 * std::f64::consts::PI * 0.2 * t).sin();
            step + slow
        });
        // A 5 deg step leaks into the band (1.8 deg at 1 Hz), in the four windows around
        // it only: not a limit cycle.
        assert!(!manoeuvre.limit_cycle, "{manoeuvre:?}");
        assert!(manoeuvre.amplitude_deg < LIMIT_CYCLE_DEG, "{manoeuvre:?}");
    }

    /// A 1 s pulse of 20 deg each way (a saturated manoeuvre) is in six windows at 1 Hz, not
    /// four periods: not a limit cycle; a 1 Hz oscillation of the same amplitude all run is.
    #[test]
    fn a_slow_pulse_is_not_a_slow_limit_cycle() {
        let pulse = detect(1e-3, 15.0, |t| match t {
            t if (7.0..7.5).contains(&t) => 20.0,
            t if (7.5..8.0).contains(&t) => -20.0,
            _ => 0.0,
        });
        assert!(!pulse.limit_cycle, "{pulse:?}");
        let cycle = detect(1e-3, 15.0, |t| {
            20.0 * (2.0 * std::f64::consts::PI * t).sin()
        });
        assert!(
            cycle.limit_cycle && (cycle.frequency_hz - 1.0).abs() < 0.26,
            "{cycle:?}"
        );
        assert_eq!(windows_needed(5.0), LIMIT_CYCLE_WINDOWS);
        assert_eq!(windows_needed(1.0), 9);
    }

    /// A command that flips every controller step (held over its 10 base frames) is a
    /// limit cycle at the Nyquist frequency, 50 Hz, with its amplitude.
    #[test]
    fn period_two_chatter_is_found_at_the_nyquist_frequency() {
        let o = detect(1e-3, 4.0, |t| {
            if ((t / 0.01 + 1e-6).floor() as i64) % 2 == 0 {
                5.0
            } else {
                -5.0
            }
        });
        // Within a bin (the Hann window's leak to 49.5 Hz has the same amplitude).
        assert!((o.frequency_hz - 50.0).abs() < 0.51, "{o:?}");
        assert!((o.amplitude_deg - 5.0).abs() < 0.1, "{o:?}");
        assert!(o.limit_cycle);
    }

    /// Each window reports its own peak as it completes (every 0.5 s once 2 s are in):
    /// silence has none, a sine that starts at 3 s shows from its first full window, and
    /// the limit-cycle flag turns on with the run's.
    #[test]
    fn each_window_reports_its_peak_as_it_completes() {
        let mut d = Detector::new(1e-3, 10);
        let mut windows = Vec::new();
        for k in 0..6000 {
            let t = k as f64 * 1e-3;
            let v = if t < 3.0 {
                0.0
            } else {
                3.0 * (2.0 * std::f64::consts::PI * 5.0 * t).sin()
            };
            if let Some(w) = d.push(v) {
                windows.push((k, w));
            }
        }
        let ends: Vec<usize> = windows.iter().map(|(k, _)| *k).collect();
        assert_eq!(ends, (0..9).map(|i| 1999 + 500 * i).collect::<Vec<_>>());
        for (k, w) in &windows {
            if *k < 3000 {
                assert_eq!(*w, WindowPeak::default(), "window ending at frame {k}");
            } else if *k >= 4999 {
                assert!((w.frequency_hz - 5.0).abs() < 0.26, "{k}: {w:?}");
                assert!((w.amplitude_deg - 3.0).abs() < 0.1, "{k}: {w:?}");
            }
        }
        let last = windows.last().map(|(_, w)| w.limit_cycle);
        assert_eq!(last, Some(d.finish().limit_cycle));
        assert!(!windows[0].1.limit_cycle);
    }

    #[test]
    fn a_run_shorter_than_a_window_has_no_oscillation() {
        let o = detect(1e-3, 1.0, |t| (30.0 * t).sin());
        assert_eq!(o, Oscillation::default());
    }
}
