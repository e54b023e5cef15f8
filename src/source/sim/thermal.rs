//! The board's thermal environment (seed §4.4.3, §5.2.3, §6.5): what temperature the sensors
//! are at, and how fast it changes — the ENC03's bias depends on both.
//!
//! Four environments:
//! - `Constant`: the board at a fixed temperature (an ideal lab);
//! - `Duct`: the seed's board as built — a fan blows room air through a duct over all sensors
//!   (§5.2.3), so they share one temperature, which follows the room air's slow fluctuations;
//! - `Chamber`: the seed's temperature chamber run (§6.5): 60, 50, 40, 30, 20, 10 °C, 20 min
//!   each, the chamber's two-point controller swinging the air ±3 °C around the set point;
//! - `ChamberCycles`: a calibration profile for the same chamber — the air ramped between
//!   10 and 60 °C and back at 2 °C/min, 20 min held at each end, cycle after cycle (90 min
//!   each). Why a calibration wants it (`calibrate temperature`): the ADXL210's in-run wander
//!   (5.8 mg, a flicker over 1–1000 s, and its rate random walk) is as large as its whole
//!   temperature effect over the seed's run, and the seed's one staircase, two hours long,
//!   holds only a handful of independent stretches of it — every fit of that run keeps ~2 mg
//!   of the wander in its curve. Cycles sweep the span again and again, so the wander, which
//!   does not repeat, averages out of the fit while the temperature effect, which does,
//!   stays; and the faster they come, the less of the random walk's power lies at their
//!   period. 2 °C/min is a common chamber ramp rate; the board (90 s lag) trails the air by
//!   3 °C on a ramp and settles within the 20 min holds (the seed's own hold time).
//!
//! In all of them the board warms itself after switch-on (the seed waited ≥ 20 min before
//! measuring) and lags the air with its thermal mass. Figures the seed does not give are marked
//! *chosen* where they are defined.

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// Self-heating of the powered board above the air, °C (chosen).
const SELF_HEATING_C: f64 = 4.0;
/// Time constant of the warm-up after switch-on, s (chosen: 99 % reached after the seed's 20 min).
const WARM_UP_TIME_CONSTANT_S: f64 = 260.0;
/// The board's lag behind the air, s (chosen; the duct's air flow keeps it short).
const BOARD_TIME_CONSTANT_S: f64 = 90.0;
/// Room air fluctuation in the duct: rms °C and correlation time s (chosen).
const DUCT_FLUCTUATION_C: f64 = 0.1;
const DUCT_CORRELATION_S: f64 = 120.0;
/// The chamber's set points, °C, each held this long (seed §6.5).
pub const CHAMBER_SETPOINTS_C: [f64; 6] = [60.0, 50.0, 40.0, 30.0, 20.0, 10.0];
pub const CHAMBER_HOLD_S: f64 = 1200.0;
/// The two-point controller's swing, ± °C (seed §4.4.3), and its period, s (chosen).
const CHAMBER_SWING_C: f64 = 3.0;
const CHAMBER_SWING_PERIOD_S: f64 = 240.0;

/// The cycling profile's end points, °C, its ramp rate, °C/s, and its hold at each end, s.
pub const CYCLE_LOW_C: f64 = 10.0;
pub const CYCLE_HIGH_C: f64 = 60.0;
const CYCLE_RAMP_C_S: f64 = 2.0 / 60.0;
const CYCLE_HOLD_S: f64 = 1200.0;

/// One cycle of the profile: hold high, ramp down, hold low, ramp up, s.
pub fn chamber_cycle_s() -> f64 {
    2.0 * (CYCLE_HOLD_S + (CYCLE_HIGH_C - CYCLE_LOW_C) / CYCLE_RAMP_C_S)
}

/// Where the board is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ThermalEnvironment {
    Constant { temp_c: f64 },
    Duct { ambient_c: f64 },
    Chamber,
    ChamberCycles,
}

/// The controller's triangle swing about its set point at time `t_s`, °C.
fn controller_swing_c(t_s: f64) -> f64 {
    let phase = (t_s / CHAMBER_SWING_PERIOD_S).rem_euclid(1.0);
    let triangle = if phase < 0.5 {
        4.0 * phase - 1.0
    } else {
        3.0 - 4.0 * phase
    };
    CHAMBER_SWING_C * triangle
}

/// The chamber air at time `t_s` of the run: set point plus the controller's triangle swing.
pub fn chamber_air_c(t_s: f64) -> f64 {
    let step =
        ((t_s / CHAMBER_HOLD_S).floor().max(0.0) as usize).min(CHAMBER_SETPOINTS_C.len() - 1);
    CHAMBER_SETPOINTS_C[step] + controller_swing_c(t_s)
}

/// The cycling profile's air at time `t_s`: its set point (held high, ramped down, held low,
/// ramped up) plus the same controller's swing.
pub fn chamber_cycles_air_c(t_s: f64) -> f64 {
    let ramp_s = (CYCLE_HIGH_C - CYCLE_LOW_C) / CYCLE_RAMP_C_S;
    let s = t_s.max(0.0).rem_euclid(chamber_cycle_s());
    let set = if s < CYCLE_HOLD_S {
        CYCLE_HIGH_C
    } else if s < CYCLE_HOLD_S + ramp_s {
        CYCLE_HIGH_C - (s - CYCLE_HOLD_S) * CYCLE_RAMP_C_S
    } else if s < 2.0 * CYCLE_HOLD_S + ramp_s {
        CYCLE_LOW_C
    } else {
        CYCLE_LOW_C + (s - 2.0 * CYCLE_HOLD_S - ramp_s) * CYCLE_RAMP_C_S
    };
    set + controller_swing_c(t_s)
}

/// The temperatures at one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Temperatures {
    /// The board (and, in the duct, every sensor), °C.
    pub board_c: f64,
    /// Its rate of change, °C/s.
    pub board_rate_c_s: f64,
}

/// The thermal state, advanced sample by sample.
pub struct ThermalModel {
    environment: ThermalEnvironment,
    /// Time since switch-on at the start of acquisition, s.
    powered_before_s: f64,
    board_c: f64,
    /// Room air fluctuation (Ornstein–Uhlenbeck), °C.
    fluctuation_c: f64,
    last_t_s: Option<f64>,
}

impl ThermalModel {
    /// `powered_before_s`: how long the board had been on when acquisition started.
    pub fn new(environment: ThermalEnvironment, powered_before_s: f64) -> Self {
        let mut model = Self {
            environment,
            powered_before_s,
            board_c: 0.0,
            fluctuation_c: 0.0,
            last_t_s: None,
        };
        // The board has followed the air long enough to be settled on it (but for the warm-up).
        model.board_c = model.target_c(0.0);
        model
    }

    fn air_c(&self, t_s: f64) -> f64 {
        match self.environment {
            ThermalEnvironment::Constant { temp_c } => temp_c,
            ThermalEnvironment::Duct { ambient_c } => ambient_c + self.fluctuation_c,
            ThermalEnvironment::Chamber => chamber_air_c(t_s),
            ThermalEnvironment::ChamberCycles => chamber_cycles_air_c(t_s),
        }
    }

    fn target_c(&self, t_s: f64) -> f64 {
        let warm = 1.0 - (-(t_s + self.powered_before_s) / WARM_UP_TIME_CONSTANT_S).exp();
        let heating = if matches!(self.environment, ThermalEnvironment::Constant { .. }) {
            0.0 // a constant environment means the board itself is held at that temperature
        } else {
            SELF_HEATING_C * warm
        };
        self.air_c(t_s) + heating
    }

    /// Advance to `t_s` and return the temperatures there.
    pub fn step<R: Rng>(&mut self, t_s: f64, rng: &mut R) -> Temperatures {
        let dt_s = self.last_t_s.map_or(0.0, |t| (t_s - t).max(0.0));
        self.last_t_s = Some(t_s);
        if matches!(self.environment, ThermalEnvironment::Duct { .. }) && dt_s > 0.0 {
            // Exact OU update: stationary rms DUCT_FLUCTUATION_C, correlation DUCT_CORRELATION_S.
            let a = (-dt_s / DUCT_CORRELATION_S).exp();
            let n: f64 = <StandardNormal as Distribution<f64>>::sample(&StandardNormal, rng);
            self.fluctuation_c =
                a * self.fluctuation_c + DUCT_FLUCTUATION_C * (1.0 - a * a).sqrt() * n;
        }
        let before = self.board_c;
        if matches!(self.environment, ThermalEnvironment::Constant { .. }) {
            self.board_c = self.target_c(t_s);
        } else if dt_s > 0.0 {
            let a = (-dt_s / BOARD_TIME_CONSTANT_S).exp();
            self.board_c = a * self.board_c + (1.0 - a) * self.target_c(t_s);
        }
        Temperatures {
            board_c: self.board_c,
            board_rate_c_s: if dt_s > 0.0 {
                (self.board_c - before) / dt_s
            } else {
                0.0
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn the_chamber_steps_down_by_ten_degrees_with_a_three_degree_swing() {
        for (k, &set) in CHAMBER_SETPOINTS_C.iter().enumerate() {
            let t0 = k as f64 * CHAMBER_HOLD_S;
            let air: Vec<f64> = (0..1200).map(|s| chamber_air_c(t0 + s as f64)).collect();
            let (lo, hi) = air
                .iter()
                .fold((f64::MAX, f64::MIN), |(l, h), &v| (l.min(v), h.max(v)));
            assert!(
                (hi - (set + 3.0)).abs() < 0.05 && (lo - (set - 3.0)).abs() < 0.05,
                "{set}: {lo}..{hi}"
            );
        }
    }

    #[test]
    fn the_cycles_hold_each_end_and_ramp_between_at_two_degrees_a_minute() {
        let cycle = chamber_cycle_s();
        assert_eq!(cycle, 2.0 * (1200.0 + 1500.0));
        let set = |t: f64| chamber_cycles_air_c(t) - controller_swing_c(t);
        assert_eq!(set(600.0), CYCLE_HIGH_C);
        assert!((set(1200.0 + 750.0) - 35.0).abs() < 1e-9);
        assert_eq!(set(2700.0 + 600.0), CYCLE_LOW_C);
        assert!((set(3900.0 + 750.0) - 35.0).abs() < 1e-9);
        // The next cycle repeats the first (the controller's swing runs on its own period).
        for t in [100.0, 2000.0, 4000.0] {
            assert!((set(cycle + t) - set(t)).abs() < 1e-9, "{t}");
        }
        // Swing included, the air stays within the ends ± the swing.
        let (lo, hi) = (0..(cycle as usize))
            .map(|s| chamber_cycles_air_c(s as f64))
            .fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(v), h.max(v)));
        assert!(
            (lo - (CYCLE_LOW_C - 3.0)).abs() < 0.05 && (hi - (CYCLE_HIGH_C + 3.0)).abs() < 0.05
        );
    }

    #[test]
    fn the_board_follows_the_chamber_with_a_lag_and_a_rate() {
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(1);
        let mut m = ThermalModel::new(ThermalEnvironment::Chamber, 3600.0);
        let mut rates = Vec::new();
        let mut last = m.step(0.0, &mut rng);
        for s in 1..(2 * 1200) {
            last = m.step(s as f64, &mut rng);
            rates.push(last.board_rate_c_s);
        }
        // After the 60 → 50 °C step the board has settled near 50 °C + self-heating.
        assert!(
            (last.board_c - (50.0 + SELF_HEATING_C)).abs() < 3.5,
            "{}",
            last.board_c
        );
        // Right after the step it cools fastest.
        let steepest = rates.iter().cloned().fold(0.0, f64::min);
        assert!(steepest < -0.05, "{steepest}");
    }

    #[test]
    fn the_duct_fluctuates_by_about_its_rms_and_warm_up_is_done_after_twenty_minutes() {
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(2);
        let mut m = ThermalModel::new(ThermalEnvironment::Duct { ambient_c: 25.0 }, 1200.0);
        let temps: Vec<f64> = (0..20_000)
            .map(|s| m.step(s as f64, &mut rng).board_c)
            .collect();
        let mean = temps.iter().sum::<f64>() / temps.len() as f64;
        assert!((mean - (25.0 + SELF_HEATING_C)).abs() < 0.1, "{mean}");
        let rms =
            (temps.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / temps.len() as f64).sqrt();
        assert!(rms > 0.02 && rms < 0.15, "{rms}");
        // Switched on just now: the warm-up is visible.
        let mut cold = ThermalModel::new(ThermalEnvironment::Duct { ambient_c: 25.0 }, 0.0);
        let start = cold.step(0.0, &mut rng).board_c;
        assert!(start < 25.5);
    }
}
