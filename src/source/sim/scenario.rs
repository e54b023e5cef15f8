//! Motion scenarios for the simulated board: a list of segments, each a smooth motion, with the
//! Cockpit commands (Null, Initialize, Feedback) scheduled at segment starts. Scenarios are
//! TOML files (`assets/scenarios/*.toml`, built in; or a user's file), read by `scenario_file`.
//!
//! Poses are smooth in time by construction (quintic blends between key poses, swings under a
//! smooth envelope), so the body rates and accelerations the simulator derives from them are
//! continuous and the truth is exact to the derivative's round-off. The built-in scenarios
//! follow what the seed did with its board (§7: standing on the floor, swings under 30° and at
//! 70°) plus what a Cockpit demo shows (heading turns, a short translation).

use crate::attitude::EulerAngles;
use crate::sample::Command;
use nalgebra::Vector3;

/// A board pose: attitude and position.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    pub angles: EulerAngles,
    pub position_world_m: Vector3<f64>,
}

/// Which Euler angle a swing moves (a scenario file's `axis`, by its lowercase name).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SwingAxis {
    Bank,
    Pitch,
    Heading,
}

/// What the board does during one segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Motion {
    /// Stay at the pose the previous segment ended in.
    Hold,
    /// Move smoothly (zero rate and acceleration at both ends) to an absolute pose; what is
    /// `None` keeps its value from the segment's start.
    MoveTo {
        bank_deg: Option<f64>,
        pitch_deg: Option<f64>,
        heading_deg: Option<f64>,
        position_m: Option<[f64; 3]>,
    },
    /// Swing one angle sinusoidally about the held pose, fading in and out over one period.
    Swing {
        axis: SwingAxis,
        amplitude_deg: f64,
        period_s: f64,
    },
    /// Circle the board's vertical around the plumb line (a cone: bank and pitch a quarter
    /// period apart), tilted by up to `amplitude_deg`, fading in and out over one period.
    Circle { amplitude_deg: f64, period_s: f64 },
    /// A foot-mounted board walking `strides` strides of `stride_m` (one foot's cycle: a
    /// stance, flat and still, then a swing), turning the heading by `turn_deg` in all, spread
    /// evenly over the swings. Each swing lifts the foot by `lift_m` and pitches it down at
    /// toe-off and up before heel strike by up to `pitch_deg`; see [`foot_swing`].
    Foot {
        strides: u32,
        stride_m: f64,
        turn_deg: f64,
        stance_fraction: f64,
        lift_m: f64,
        pitch_deg: f64,
    },
    /// Travel along the held heading at `speed_m_s`, reaching it and stopping smoothly within
    /// `ramp_s`; a walk also bobs the board `bob_m` up and down with every step and sways it
    /// `sway_deg` in bank once per two steps (a drive does neither).
    Walk {
        speed_m_s: f64,
        ramp_s: f64,
        step_hz: f64,
        bob_m: f64,
        sway_deg: f64,
    },
    /// A rate table: turn about the world's vertical at `rate_dps` (counter-clockwise seen
    /// from above, the right-hand rule about up), reaching the rate and stopping smoothly
    /// within `ramp_s`, at the held bank and pitch — so the board turns about whichever of
    /// its axes the pose points up.
    Spin { rate_dps: f64, ramp_s: f64 },
}

/// Distance travelled after `tau_s` of a walk of `duration_s` (the speed ramps with a quintic
/// smoothstep whose integral is x⁴(2.5 − 3x + x²)); linear in the speed, so also the angle a
/// spin has turned.
fn walked_m(speed_m_s: f64, ramp_s: f64, duration_s: f64, tau_s: f64) -> f64 {
    let ramp = ramp_s.min(duration_s / 2.0);
    let integral = |x: f64| {
        let x = x.clamp(0.0, 1.0);
        x.powi(4) * (2.5 - 3.0 * x + x * x)
    };
    let total = speed_m_s * (duration_s - ramp);
    if tau_s < ramp {
        speed_m_s * ramp * integral(tau_s / ramp)
    } else if tau_s > duration_s - ramp {
        total - speed_m_s * ramp * integral((duration_s - tau_s) / ramp)
    } else {
        speed_m_s * (0.5 * ramp + (tau_s - ramp))
    }
}

/// One piece of a scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    pub label: String,
    pub duration_s: f64,
    pub motion: Motion,
    /// Commands issued at the start of the segment, in order.
    pub commands: Vec<Command>,
}

/// A named sequence of segments.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub name: String,
    pub description: String,
    /// Where the board is, thermally (default: the seed's fan duct in a 25 °C room).
    pub environment: super::thermal::ThermalEnvironment,
    /// A GPS receiver on the board, if the scenario has one.
    pub gps: Option<super::gps::GpsSettings>,
    /// The built-in board the scenario is made for (`--board` overrides it); None: the seed's.
    pub board: Option<String>,
    pub segments: Vec<Segment>,
    /// Start pose of each segment, precomputed (index i is the pose when segment i starts).
    start_poses: Vec<Pose>,
    /// Start time of each segment.
    start_times_s: Vec<f64>,
}

/// Names of the built-in scenarios, the default first.
pub const SCENARIO_NAMES: [&str; 14] = [
    "demo",
    "still",
    "loop",
    "circle30",
    "circle70",
    "swing30",
    "swing70",
    "chamber",
    "walk",
    "drive",
    "foot",
    "multipos",
    "turntable",
    "chambercal",
];

impl Scenario {
    /// A built-in scenario by name (`assets/scenarios/NAME.toml`, compiled in).
    pub fn builtin(name: &str) -> Option<Self> {
        let text = super::scenario_file::builtin_text(name)?;
        // The built-in files are checked by the tests; failing here is a build defect.
        Some(
            super::scenario_file::parse(text, &format!("assets/scenarios/{name}.toml"))
                .expect("built-in scenario is valid"),
        )
    }

    /// The file a `--scenario` argument names, if it names one (else it is a built-in name).
    pub fn file_arg(arg: &str) -> Option<&std::path::Path> {
        (arg.ends_with(".toml") || arg.contains(std::path::MAIN_SEPARATOR))
            .then(|| std::path::Path::new(arg))
    }

    /// A scenario named on the command line: a built-in name, or a path to a `.toml` file.
    pub fn resolve(arg: &str) -> anyhow::Result<Self> {
        if let Some(path) = Self::file_arg(arg) {
            return super::scenario_file::load(path);
        }
        Self::builtin(arg).ok_or_else(|| {
            anyhow::anyhow!(
                "unknown scenario '{arg}' (built-in: {}; or a scenario file ending in .toml)",
                SCENARIO_NAMES.join(", ")
            )
        })
    }

    /// A scenario from its segments.
    pub fn new(name: String, description: String, segments: Vec<Segment>) -> Self {
        let mut start_poses = Vec::with_capacity(segments.len());
        let mut start_times_s = Vec::with_capacity(segments.len());
        let mut pose = Pose::default();
        let mut t = 0.0;
        for s in &segments {
            start_poses.push(pose);
            start_times_s.push(t);
            pose = end_pose(&pose, s);
            t += s.duration_s;
        }
        Self {
            name,
            description,
            environment: super::thermal::ThermalEnvironment::Duct { ambient_c: 25.0 },
            gps: None,
            board: None,
            segments,
            start_poses,
            start_times_s,
        }
    }

    /// Total length of the scenario.
    pub fn duration_s(&self) -> f64 {
        self.segments.iter().map(|s| s.duration_s).sum()
    }

    /// All scheduled commands with their times, in order.
    pub fn schedule(&self) -> Vec<(f64, Command)> {
        self.segments
            .iter()
            .zip(&self.start_times_s)
            .flat_map(|(s, &t)| s.commands.iter().map(move |&c| (t, c)))
            .collect()
    }

    /// Label of the segment running at `t_s` (the last one after the end).
    pub fn segment_at(&self, t_s: f64) -> usize {
        self.start_times_s
            .partition_point(|&start| start <= t_s)
            .saturating_sub(1)
    }

    /// The true pose at any time. After the last segment the board rests where it ended.
    pub fn pose_at(&self, t_s: f64) -> Pose {
        let i = self.segment_at(t_s);
        let Some(s) = self.segments.get(i) else {
            return Pose::default();
        };
        let tau_s = (t_s - self.start_times_s[i]).clamp(0.0, s.duration_s);
        pose_in_segment(&self.start_poses[i], s, tau_s)
    }
}

/// Quintic smoothstep: 0 → 1 with zero first and second derivatives at both ends.
fn smoothstep5(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * x * (10.0 + x * (-15.0 + 6.0 * x))
}

/// Fade in over the first period and out over the last, so a periodic motion's rate and
/// acceleration start and end at zero.
fn fade_envelope(duration_s: f64, period_s: f64, tau_s: f64) -> f64 {
    let fade_s = period_s.min(duration_s / 2.0);
    smoothstep5(tau_s / fade_s) * smoothstep5((duration_s - tau_s) / fade_s)
}

/// Where a swinging foot is at fraction `x` of its swing, each part as a fraction of its
/// full value.
struct FootSwing {
    /// Of the stride (0 → 1).
    forward: f64,
    /// Of the lift (0 → 1 → 0).
    lift: f64,
    /// Of the pitch amplitude: −1 near toe-off (heel up, toe down), +1 before heel strike
    /// (toe up), 0 at both ends.
    pitch: f64,
}

/// The swing of a foot (Perry & Burnfield, "Gait Analysis", 2010, ch. 2: toe-off with the
/// heel raised, the foot pitched toe-up at initial contact, flat through stance). Each part
/// and its first two derivatives are zero at both ends (x³(1−x)³ factors, quintic
/// smoothstep), so the foot leaves and reaches stance with zero velocity, rate and
/// acceleration: the stance is truly still, as a zero-velocity update assumes.
fn foot_swing(x: f64) -> FootSwing {
    let x = x.clamp(0.0, 1.0);
    let bump = 64.0 * (x * (1.0 - x)).powi(3);
    // The peak of bump·(1 − 2x), at x ≈ 0.31, is 0.23802: normalise it to ±1.
    const PITCH_PEAK: f64 = 0.238_018_4;
    FootSwing {
        forward: smoothstep5(x),
        lift: bump,
        pitch: -bump * (1.0 - 2.0 * x) / PITCH_PEAK,
    }
}

/// Σ of the unit chords of the first `k` strides, stride j along heading h0 + δ·(j + ½): in
/// closed form (a sum of equally turning unit vectors is a chord of a circle), so a pose costs
/// the same at the thousandth stride as at the first.
fn chords_sum(h0_rad: f64, delta_rad: f64, k: u32) -> Vector3<f64> {
    let k = f64::from(k);
    let mean = h0_rad + delta_rad * k / 2.0;
    let half = delta_rad / 2.0;
    // sin(kδ/2) / sin(δ/2) → k as δ → 0.
    let length = if half.abs() < 1e-9 {
        k
    } else {
        (k * half).sin() / half.sin()
    };
    heading_direction(mean) * length
}

/// Unit vector of a heading in the world (ENU).
fn heading_direction(heading_rad: f64) -> Vector3<f64> {
    Vector3::new(heading_rad.sin(), heading_rad.cos(), 0.0)
}

fn end_pose(start: &Pose, segment: &Segment) -> Pose {
    match segment.motion {
        Motion::Foot { .. } | Motion::Spin { .. } => {
            pose_in_segment(start, segment, segment.duration_s)
        }
        Motion::Hold | Motion::Swing { .. } | Motion::Circle { .. } => *start,
        Motion::Walk {
            speed_m_s, ramp_s, ..
        } => Pose {
            angles: start.angles,
            position_world_m: start.position_world_m
                + heading_direction(start.angles.heading_rad)
                    * walked_m(speed_m_s, ramp_s, segment.duration_s, segment.duration_s),
        },
        Motion::MoveTo {
            bank_deg,
            pitch_deg,
            heading_deg,
            position_m,
        } => {
            let keep = |v: Option<f64>, start_rad: f64| v.map_or(start_rad, f64::to_radians);
            Pose {
                angles: EulerAngles {
                    bank_rad: keep(bank_deg, start.angles.bank_rad),
                    pitch_rad: keep(pitch_deg, start.angles.pitch_rad),
                    heading_rad: keep(heading_deg, start.angles.heading_rad),
                },
                position_world_m: position_m.map_or(start.position_world_m, Vector3::from),
            }
        }
    }
}

fn pose_in_segment(start: &Pose, s: &Segment, tau_s: f64) -> Pose {
    match s.motion {
        Motion::Hold => *start,
        Motion::Spin { rate_dps, ramp_s } => {
            // The turned angle is the ramped rate's integral (the walk's distance, in
            // degrees); heading runs clockwise, so a counter-clockwise turn lowers it.
            let mut pose = *start;
            pose.angles.heading_rad -= walked_m(rate_dps, ramp_s, s.duration_s, tau_s).to_radians();
            pose
        }
        Motion::Foot {
            strides,
            stride_m,
            turn_deg,
            stance_fraction,
            lift_m,
            pitch_deg,
        } => {
            let n = f64::from(strides.max(1));
            let period_s = s.duration_s / n;
            let turn_per_stride_rad = turn_deg.to_radians() / n;
            // Stride k starts at heading h0 + k·turn/n and moves along the chord of its turn.
            let k = ((tau_s / period_s).floor() as u32).min(strides.max(1) - 1);
            let u = (tau_s / period_s - f64::from(k)).clamp(0.0, 1.0);
            let h0 = start.angles.heading_rad;
            let chord = |j: u32| {
                heading_direction(h0 + turn_per_stride_rad * (f64::from(j) + 0.5)) * stride_m
            };
            let mut pose = *start;
            pose.position_world_m += chords_sum(h0, turn_per_stride_rad, k) * stride_m;
            pose.angles.heading_rad = h0 + turn_per_stride_rad * f64::from(k);
            if u > stance_fraction {
                let x = (u - stance_fraction) / (1.0 - stance_fraction);
                let swing = foot_swing(x);
                pose.position_world_m += chord(k) * swing.forward;
                pose.position_world_m.z += lift_m * swing.lift;
                pose.angles.heading_rad += turn_per_stride_rad * swing.forward;
                pose.angles.pitch_rad += pitch_deg.to_radians() * swing.pitch;
            }
            pose
        }
        Motion::MoveTo { .. } => {
            let end = end_pose(start, s);
            let w = smoothstep5(tau_s / s.duration_s);
            // Heading takes the short way round.
            let d_heading =
                crate::attitude::wrap_pi(end.angles.heading_rad - start.angles.heading_rad);
            Pose {
                angles: EulerAngles {
                    bank_rad: start.angles.bank_rad
                        + w * (end.angles.bank_rad - start.angles.bank_rad),
                    pitch_rad: start.angles.pitch_rad
                        + w * (end.angles.pitch_rad - start.angles.pitch_rad),
                    heading_rad: start.angles.heading_rad + w * d_heading,
                },
                position_world_m: start.position_world_m.lerp(&end.position_world_m, w),
            }
        }
        Motion::Walk {
            speed_m_s,
            ramp_s,
            step_hz,
            bob_m,
            sway_deg,
        } => {
            let envelope = fade_envelope(s.duration_s, ramp_s, tau_s);
            let phase = std::f64::consts::TAU * step_hz * tau_s;
            let mut pose = *start;
            pose.position_world_m += heading_direction(start.angles.heading_rad)
                * walked_m(speed_m_s, ramp_s, s.duration_s, tau_s);
            pose.position_world_m.z += bob_m * envelope * phase.sin();
            pose.angles.bank_rad += sway_deg.to_radians() * envelope * (0.5 * phase).sin();
            pose
        }
        Motion::Circle {
            amplitude_deg,
            period_s,
        } => {
            let tilt_rad =
                amplitude_deg.to_radians() * fade_envelope(s.duration_s, period_s, tau_s);
            let (sin, cos) = (std::f64::consts::TAU * tau_s / period_s).sin_cos();
            let mut pose = *start;
            pose.angles.bank_rad += tilt_rad * sin;
            pose.angles.pitch_rad += tilt_rad * cos;
            pose
        }
        Motion::Swing {
            axis,
            amplitude_deg,
            period_s,
        } => {
            let envelope = fade_envelope(s.duration_s, period_s, tau_s);
            let offset_rad = amplitude_deg.to_radians()
                * envelope
                * (std::f64::consts::TAU * tau_s / period_s).sin();
            let mut pose = *start;
            match axis {
                SwingAxis::Bank => pose.angles.bank_rad += offset_rad,
                SwingAxis::Pitch => pose.angles.pitch_rad += offset_rad,
                SwingAxis::Heading => pose.angles.heading_rad += offset_rad,
            }
            pose
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_exists_starts_level_and_nulls_first() {
        for name in SCENARIO_NAMES {
            let s = Scenario::builtin(name).expect(name);
            assert_eq!(s.pose_at(0.0), Pose::default());
            let schedule = s.schedule();
            assert_eq!(schedule[0].1, Command::NullStart);
            assert!(schedule.iter().any(|&(_, c)| c == Command::Initialize));
        }
        assert!(Scenario::builtin("nope").is_none());
    }

    #[test]
    fn demo_is_about_two_minutes_and_reaches_seventy_degrees() {
        let s = Scenario::builtin("demo").unwrap();
        assert!((100.0..=150.0).contains(&s.duration_s()));
        let max_bank = (0..12_500)
            .map(|k| {
                s.pose_at(k as f64 * 0.01)
                    .angles
                    .bank_rad
                    .to_degrees()
                    .abs()
            })
            .fold(0.0, f64::max);
        assert!((60.0..=70.0 + 1e-9).contains(&max_bank), "{max_bank}");
        // It ends at rest where it started.
        assert!(s.pose_at(s.duration_s()).position_world_m.norm() < 1e-12);
    }

    #[test]
    fn circling_tilts_the_vertical_by_the_amplitude_all_the_way_round() {
        let s = Scenario::builtin("circle30").unwrap();
        // Mid-run (fully faded in): the tilt of the vertical stays at 25° while its direction turns.
        let tilt = |t: f64| {
            let q = s.pose_at(t).angles.to_quaternion();
            (q * Vector3::z()).angle(&Vector3::z()).to_degrees()
        };
        for k in 0..20 {
            let t = 45.0 + k as f64 * 0.5;
            assert!((tilt(t) - 25.0).abs() < 0.5, "{t} s: {}°", tilt(t));
        }
        assert!(tilt(s.duration_s()) < 1e-9);
    }

    #[test]
    fn a_walk_covers_its_distance_smoothly_along_the_heading() {
        let s = Scenario::builtin("walk").unwrap();
        // The first leg walks north at 1.4 m/s for 11 s: 14 m (half of each 1 s ramp is lost).
        let i = s
            .segments
            .iter()
            .position(|g| matches!(g.motion, Motion::Walk { .. }))
            .unwrap();
        let (t0, d) = (s.start_times_s[i], s.segments[i].duration_s);
        let start = s.pose_at(t0).position_world_m;
        let end = s.pose_at(t0 + d).position_world_m;
        assert!(
            ((end - start).y - 1.4 * (d - 1.0)).abs() < 1e-9,
            "{}",
            (end - start).y
        );
        assert!((end - start).x.abs() < 1e-9);
        // Speed is continuous: no jump at the ramps.
        let speed = |t: f64| {
            (s.pose_at(t + 1e-3).position_world_m.y - s.pose_at(t - 1e-3).position_world_m.y) / 2e-3
        };
        assert!(speed(t0 + 0.999).abs() > 1.3 && speed(t0 + 1.001) < 1.41);
        assert!(speed(t0 + 0.01) < 0.01);
    }

    #[test]
    fn the_foot_walk_closes_its_loop_in_strides_a_seed_board_cannot_follow() {
        let s = Scenario::builtin("foot").unwrap();
        assert_eq!(s.board.as_deref(), Some("icm42688"));
        let dt = 1.0 / 300.0;
        let n = (s.duration_s() / dt) as usize;
        let (mut walked_m, mut peak_rate, mut still_s) = (0.0, 0.0f64, 0.0);
        let mut previous = s.pose_at(0.0).position_world_m;
        for k in 1..=n {
            let t = k as f64 * dt;
            let kin = crate::source::sim::kinematics_at(&s, t, 25.0);
            let p = kin.truth.position_world_m;
            walked_m += (p - previous).xy().norm();
            previous = p;
            peak_rate = peak_rate.max(kin.body_rate_rad_s.norm().to_degrees());
            if kin.truth.velocity_world_m_s.norm() < 1e-9 && kin.body_rate_rad_s.norm() < 1e-9 {
                still_s += dt;
            }
        }
        // 2 × 30.8 m + 2 × 19.6 m + 4 corners of 2 m, back to the start.
        assert!((walked_m - 108.8).abs() < 0.05, "{walked_m} m");
        assert!(s.pose_at(s.duration_s()).position_world_m.norm() < 1e-9);
        // The swings turn far beyond the seed's ENV05 (80 °/s), within the ICM-42688's 2000.
        assert!((300.0..1000.0).contains(&peak_rate), "{peak_rate} °/s");
        // The stances are truly still: 40 % of each walked stride, 30 % of each jogged one,
        // plus the rests (12 s before, 5 s after).
        let strides_still_s = 0.4 * (24.2 + 4.0 * 2.2 + 15.4 + 15.4) + 0.3 * 10.5;
        assert!(
            (still_s - (17.0 + strides_still_s)).abs() < 0.5,
            "{still_s} s still"
        );
    }

    #[test]
    fn poses_are_continuous_across_segment_boundaries() {
        let s = Scenario::builtin("demo").unwrap();
        let mut t = 0.0;
        for seg in &s.segments {
            t += seg.duration_s;
            let a = s.pose_at(t - 1e-7);
            let b = s.pose_at(t + 1e-7);
            let d = a.angles.to_quaternion().angle_to(&b.angles.to_quaternion());
            assert!(d < 1e-5, "jump of {d} rad at {t} s ({})", seg.label);
            assert!((a.position_world_m - b.position_world_m).norm() < 1e-6);
        }
    }
}
