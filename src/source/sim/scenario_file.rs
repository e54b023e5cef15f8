//! Scenario files: TOML, one `[[segment]]` table per piece of motion, readable and editable by
//! a user (format in the README, "Scenario files"). The built-in scenarios are the files in
//! `assets/scenarios/`, compiled in.
//!
//! A mistake is reported with the file, the line and the field: syntax, unknown fields and
//! wrong types by the TOML parser, impossible values (a negative duration, a swing without a
//! period, an unknown command) by the checks here.

use super::gps::GpsSettings;
use super::scenario::{Motion, SCENARIO_NAMES, Scenario, Segment, SwingAxis};
use super::thermal::ThermalEnvironment;
use crate::sample::Command;
use crate::toml_file::{TablePlace, TomlFile};
use anyhow::{Result, anyhow, bail};
use serde::Deserialize;
use std::path::Path;

const BUILTIN: [(&str, &str); 14] = [
    ("demo", include_str!("../../../assets/scenarios/demo.toml")),
    (
        "still",
        include_str!("../../../assets/scenarios/still.toml"),
    ),
    ("loop", include_str!("../../../assets/scenarios/loop.toml")),
    (
        "circle30",
        include_str!("../../../assets/scenarios/circle30.toml"),
    ),
    (
        "circle70",
        include_str!("../../../assets/scenarios/circle70.toml"),
    ),
    (
        "swing30",
        include_str!("../../../assets/scenarios/swing30.toml"),
    ),
    (
        "swing70",
        include_str!("../../../assets/scenarios/swing70.toml"),
    ),
    (
        "chamber",
        include_str!("../../../assets/scenarios/chamber.toml"),
    ),
    ("walk", include_str!("../../../assets/scenarios/walk.toml")),
    (
        "drive",
        include_str!("../../../assets/scenarios/drive.toml"),
    ),
    ("foot", include_str!("../../../assets/scenarios/foot.toml")),
    (
        "multipos",
        include_str!("../../../assets/scenarios/multipos.toml"),
    ),
    (
        "turntable",
        include_str!("../../../assets/scenarios/turntable.toml"),
    ),
    (
        "chambercal",
        include_str!("../../../assets/scenarios/chambercal.toml"),
    ),
];

/// The text of a built-in scenario.
pub fn builtin_text(name: &str) -> Option<&'static str> {
    // Checked by a test as well: a release build has no debug assertions.
    debug_assert!(BUILTIN.iter().map(|b| b.0).eq(SCENARIO_NAMES));
    BUILTIN
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, text)| *text)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    name: String,
    #[serde(default)]
    description: String,
    /// The built-in board the scenario is made for (`--board` overrides it).
    board: Option<String>,
    environment: Option<FileEnvironment>,
    gps: Option<FileGps>,
    segment: Vec<FileSegment>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileGps {
    /// Epochs per second, 1–4 (a u-blox of the seed's time gave 1 Hz).
    rate_hz: f64,
    /// Horizontal error, 1 σ per axis, m.
    #[serde(default = "default_gps_noise_m")]
    noise_m: f64,
    /// [[from_s, to_s], …] without a fix.
    #[serde(default)]
    outages_s: Vec<[f64; 2]>,
    /// Correlation time of the position error, s (0: white, independent per fix).
    #[serde(default = "default_gps_correlation_s")]
    correlation_s: f64,
    /// [[t_s, east_m, north_m], …]: the fix at t_s jumps by that much (a multipath glitch).
    #[serde(default)]
    glitches: Vec<[f64; 3]>,
}

fn default_gps_correlation_s() -> f64 {
    super::gps::DEFAULT_CORRELATION_S
}

fn default_gps_noise_m() -> f64 {
    2.5
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileEnvironment {
    /// constant, duct (default), chamber (the seed's run) or chamber_cycles (a calibration profile).
    thermal: ThermalName,
    /// The room (duct) or the board (constant), °C; default 25.
    temp_c: Option<f64>,
}

#[derive(Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
enum ThermalName {
    Constant,
    Duct,
    Chamber,
    ChamberCycles,
}

/// A segment's `motion`: serde reads the name, strum gives it back for messages.
#[derive(Deserialize, Clone, Copy, PartialEq, Eq, strum::IntoStaticStr)]
#[serde(rename_all = "snake_case")]
#[strum(serialize_all = "snake_case")]
enum FileMotion {
    Hold,
    MoveTo,
    Swing,
    Circle,
    Walk,
    Drive,
    Foot,
    Spin,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "snake_case")]
enum FileCommand {
    NullStart,
    NullStop,
    Initialize,
    FeedbackOn,
    FeedbackOff,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileSegment {
    label: String,
    duration_s: f64,
    motion: FileMotion,
    #[serde(default)]
    commands: Vec<FileCommand>,
    // move_to (absolute; an omitted angle or position keeps its value)
    bank_deg: Option<f64>,
    pitch_deg: Option<f64>,
    heading_deg: Option<f64>,
    position_m: Option<[f64; 3]>,
    // swing
    axis: Option<SwingAxis>,
    amplitude_deg: Option<f64>,
    period_s: Option<f64>,
    // walk
    speed_m_s: Option<f64>,
    step_hz: Option<f64>,
    bob_m: Option<f64>,
    // foot (strides of a foot-mounted board)
    strides: Option<u32>,
    stride_m: Option<f64>,
    turn_deg: Option<f64>,
    stance_fraction: Option<f64>,
    lift_m: Option<f64>,
    // spin (a rate table)
    rate_dps: Option<f64>,
    ramp_s: Option<f64>,
}

/// A car reaches its speed (and stops) in this long, s (chosen: about 0.2 g at 10 m/s).
const DRIVE_RAMP_S: f64 = 5.0;

/// Read a scenario file.
pub fn load(path: &Path) -> Result<Scenario> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| anyhow!("cannot read scenario file {}: {e}", path.display()))?;
    parse(&text, &path.display().to_string())
}

/// Parse a scenario; `file` names it in error messages.
pub fn parse(text: &str, file: &str) -> Result<Scenario> {
    let doc = TomlFile::parse(text, file)?;
    let parsed: File = doc.deserialize()?;
    if parsed.segment.is_empty() {
        bail!("{file}: no [[segment]]: a scenario needs at least one");
    }
    let mut segments = Vec::with_capacity(parsed.segment.len());
    for (s, table) in parsed.segment.iter().zip(doc.array_tables("segment")) {
        let at = doc.value_place(table, format!("segment '{}'", s.label));
        if !(s.duration_s > 0.0 && s.duration_s.is_finite()) {
            bail!(
                "{}: duration_s must be a positive number of seconds",
                at.key("duration_s")
            );
        }
        let misplaced = |fields: &[(&str, bool)]| -> Result<()> {
            match fields.iter().find(|(_, present)| *present) {
                Some((field, _)) => bail!(
                    "{}: {field} does not belong to motion = \"{}\"",
                    at.key(field),
                    <&str>::from(s.motion)
                ),
                None => Ok(()),
            }
        };
        let move_fields = [
            ("bank_deg", s.bank_deg.is_some()),
            ("pitch_deg", s.pitch_deg.is_some()),
            ("heading_deg", s.heading_deg.is_some()),
            ("position_m", s.position_m.is_some()),
        ];
        let swing_fields = [
            ("axis", s.axis.is_some()),
            ("amplitude_deg", s.amplitude_deg.is_some()),
            ("period_s", s.period_s.is_some()),
        ];
        let walk_fields = [
            ("speed_m_s", s.speed_m_s.is_some()),
            ("step_hz", s.step_hz.is_some()),
            ("bob_m", s.bob_m.is_some()),
        ];
        let foot_fields = [
            ("strides", s.strides.is_some()),
            ("stride_m", s.stride_m.is_some()),
            ("turn_deg", s.turn_deg.is_some()),
            ("stance_fraction", s.stance_fraction.is_some()),
            ("lift_m", s.lift_m.is_some()),
        ];
        if s.motion != FileMotion::Foot {
            misplaced(&foot_fields)?;
        }
        let spin_fields = [
            ("rate_dps", s.rate_dps.is_some()),
            ("ramp_s", s.ramp_s.is_some()),
        ];
        if s.motion != FileMotion::Spin {
            misplaced(&spin_fields)?;
        }
        match s.motion {
            FileMotion::Walk => {}
            // A drive has a speed, but no steps.
            FileMotion::Drive => misplaced(&walk_fields[1..])?,
            _ => misplaced(&walk_fields)?,
        }
        let motion = match s.motion {
            FileMotion::Spin => {
                misplaced(&move_fields)?;
                misplaced(&swing_fields)?;
                spin_motion(&at, s)?
            }
            FileMotion::Foot => {
                // The foot's pitch is its own (pitch_deg: its amplitude), not a pose to move to.
                misplaced(&[move_fields[0], move_fields[2], move_fields[3]])?;
                misplaced(&swing_fields)?;
                foot_motion(&at, s)?
            }
            FileMotion::Hold => {
                misplaced(&move_fields)?;
                misplaced(&swing_fields)?;
                Motion::Hold
            }
            FileMotion::MoveTo => {
                misplaced(&swing_fields)?;
                let angles = [s.bank_deg, s.pitch_deg, s.heading_deg];
                for (value, field) in angles.iter().zip(["bank_deg", "pitch_deg", "heading_deg"]) {
                    if value.is_some_and(|v| !v.is_finite()) {
                        bail!(
                            "{}: {field} must be a finite number of degrees",
                            at.key(field)
                        );
                    }
                }
                if s.position_m
                    .is_some_and(|p| p.iter().any(|v| !v.is_finite()))
                {
                    bail!(
                        "{}: position_m must be three finite numbers of metres",
                        at.key("position_m")
                    );
                }
                Motion::MoveTo {
                    bank_deg: s.bank_deg,
                    pitch_deg: s.pitch_deg,
                    heading_deg: s.heading_deg,
                    position_m: s.position_m,
                }
            }
            FileMotion::Walk => {
                misplaced(&move_fields)?;
                misplaced(&swing_fields)?;
                let speed_m_s = s
                    .speed_m_s
                    .ok_or_else(|| anyhow!("{at}: a walk needs speed_m_s"))?;
                let step_hz = s.step_hz.unwrap_or(1.8);
                let bob_m = s.bob_m.unwrap_or(0.03);
                if !(speed_m_s > 0.0 && speed_m_s <= 10.0) {
                    bail!("{}: speed_m_s must be in (0, 10] m/s", at.key("speed_m_s"));
                }
                if !(step_hz > 0.0 && step_hz <= 5.0 && (0.0..=0.2).contains(&bob_m)) {
                    bail!(
                        "{}: step_hz must be in (0, 5] Hz and bob_m in [0, 0.2] m",
                        at.key(if step_hz > 0.0 && step_hz <= 5.0 {
                            "bob_m"
                        } else {
                            "step_hz"
                        })
                    );
                }
                if s.duration_s < 2.0 {
                    bail!(
                        "{}: a walk needs at least 2 s (1 s to start, 1 s to stop)",
                        at.key("duration_s")
                    );
                }
                Motion::Walk {
                    speed_m_s,
                    ramp_s: 1.0,
                    step_hz,
                    bob_m,
                    sway_deg: 2.0,
                }
            }
            FileMotion::Drive => {
                misplaced(&move_fields)?;
                misplaced(&swing_fields)?;
                let speed_m_s = s
                    .speed_m_s
                    .ok_or_else(|| anyhow!("{at}: a drive needs speed_m_s"))?;
                if !(speed_m_s > 0.0 && speed_m_s <= 70.0) {
                    bail!("{}: speed_m_s must be in (0, 70] m/s", at.key("speed_m_s"));
                }
                if s.duration_s < 2.0 * DRIVE_RAMP_S {
                    bail!(
                        "{}: a drive needs at least {} s ({DRIVE_RAMP_S} s to start and to stop)",
                        at.key("duration_s"),
                        2.0 * DRIVE_RAMP_S
                    );
                }
                Motion::Walk {
                    speed_m_s,
                    ramp_s: DRIVE_RAMP_S,
                    step_hz: 1.0,
                    bob_m: 0.0,
                    sway_deg: 0.0,
                }
            }
            FileMotion::Circle => {
                misplaced(&move_fields)?;
                misplaced(&swing_fields[..1])?;
                let (amplitude_deg, period_s) =
                    periodic(&at, "a circle", s.amplitude_deg, s.period_s)?;
                if amplitude_deg.abs() >= 90.0 {
                    bail!(
                        "{}: a circle's amplitude_deg must stay under 90°",
                        at.key("amplitude_deg")
                    );
                }
                Motion::Circle {
                    amplitude_deg,
                    period_s,
                }
            }
            FileMotion::Swing => {
                misplaced(&move_fields)?;
                let axis = s.axis.ok_or_else(|| {
                    anyhow!(
                        "{}: a swing needs axis = \"bank\", \"pitch\" or \"heading\"",
                        at.key("axis")
                    )
                })?;
                let (amplitude_deg, period_s) =
                    periodic(&at, "a swing", s.amplitude_deg, s.period_s)?;
                Motion::Swing {
                    axis,
                    amplitude_deg,
                    period_s,
                }
            }
        };
        let commands = s
            .commands
            .iter()
            .map(|c| match c {
                FileCommand::NullStart => Command::NullStart,
                FileCommand::NullStop => Command::NullStop,
                FileCommand::Initialize => Command::Initialize,
                FileCommand::FeedbackOn => Command::Feedback(true),
                FileCommand::FeedbackOff => Command::Feedback(false),
            })
            .collect();
        segments.push(Segment {
            label: s.label.clone(),
            duration_s: s.duration_s,
            motion,
            commands,
        });
    }
    let mut scenario = Scenario::new(parsed.name, parsed.description, segments);
    if let Some(name) = &parsed.board {
        if !crate::board::description::BUILTIN_BOARDS
            .iter()
            .any(|b| b.0 == name)
        {
            let names: Vec<&str> = crate::board::description::BUILTIN_BOARDS
                .iter()
                .map(|b| b.0)
                .collect();
            bail!(
                "{}: board = \"{name}\" is not a built-in board ({})",
                doc.top("").key_line("board"),
                names.join(", ")
            );
        }
        scenario.board = Some(name.clone());
    }
    if let Some(e) = &parsed.environment {
        let at = doc.table(&["environment"], "[environment]");
        let temp_c = e.temp_c.unwrap_or(25.0);
        if !(-40.0..=85.0).contains(&temp_c) {
            bail!(
                "{}: temp_c = {temp_c} is outside the parts' −40…85 °C",
                at.key("temp_c")
            );
        }
        scenario.environment = match e.thermal {
            ThermalName::Constant => ThermalEnvironment::Constant { temp_c },
            ThermalName::Duct => ThermalEnvironment::Duct { ambient_c: temp_c },
            ThermalName::Chamber | ThermalName::ChamberCycles if e.temp_c.is_some() => {
                bail!(
                    "{}: the chamber runs its own profile; temp_c does not apply",
                    at.key("temp_c")
                )
            }
            ThermalName::Chamber => ThermalEnvironment::Chamber,
            ThermalName::ChamberCycles => ThermalEnvironment::ChamberCycles,
        };
    }
    if let Some(g) = &parsed.gps {
        let at = doc.table(&["gps"], "[gps]");
        if !(1.0..=4.0).contains(&g.rate_hz) {
            bail!(
                "{}: rate_hz = {} is outside a receiver's 1–4 Hz",
                at.key("rate_hz"),
                g.rate_hz
            );
        }
        if !(g.noise_m >= 0.0 && g.noise_m <= 100.0) {
            bail!("{}: noise_m must be in [0, 100] m", at.key("noise_m"));
        }
        if let Some([a, b]) = g.outages_s.iter().find(|[a, b]| !(a < b && *a >= 0.0)) {
            bail!(
                "{}: outage [{a}, {b}] must be [from_s, to_s] with 0 ≤ from_s < to_s",
                at.key("outages_s")
            );
        }
        if !(g.correlation_s >= 0.0 && g.correlation_s <= 3600.0) {
            bail!(
                "{}: correlation_s must be in [0, 3600] s",
                at.key("correlation_s")
            );
        }
        if let Some(bad) = g
            .glitches
            .iter()
            .find(|v| !(v[0] >= 0.0 && v.iter().all(|x| x.is_finite())))
        {
            bail!(
                "{}: glitch {bad:?} must be [t_s, east_m, north_m] with t_s ≥ 0",
                at.key("glitches")
            );
        }
        scenario.gps = Some(GpsSettings {
            rate_hz: g.rate_hz,
            noise_m: g.noise_m,
            outages_s: g.outages_s.iter().map(|&[a, b]| (a, b)).collect(),
            correlation_s: g.correlation_s,
            glitches: g
                .glitches
                .iter()
                .map(|&[t, e, n]| (t, nalgebra::Vector3::new(e, n, 0.0)))
                .collect(),
        });
    }
    Ok(scenario)
}

/// The strides of a foot-mounted board, checked. A stride is one foot's cycle, 0.5–2.5 s
/// (running to a slow walk); what the file leaves out is a walk's (Perry & Burnfield 2010:
/// the foot flat and still for 40 % of the cycle, lifted ~15 cm at the ankle, pitched ~30°
/// at toe-off and heel strike).
fn foot_motion(at: &TablePlace, s: &FileSegment) -> Result<Motion> {
    let strides = s
        .strides
        .ok_or_else(|| anyhow!("{at}: a foot segment needs strides"))?;
    let stride_m = s
        .stride_m
        .ok_or_else(|| anyhow!("{at}: a foot segment needs stride_m"))?;
    if strides == 0 {
        bail!("{}: strides must be at least 1", at.key("strides"));
    }
    let period_s = s.duration_s / f64::from(strides);
    if !(0.5..=2.5).contains(&period_s) {
        bail!(
            "{}: {strides} strides in {} s is {period_s:.2} s a stride, outside a walker's or runner's 0.5–2.5 s",
            at.key("duration_s"),
            s.duration_s
        );
    }
    if !(stride_m > 0.0 && stride_m <= 4.0) {
        bail!("{}: stride_m must be in (0, 4] m", at.key("stride_m"));
    }
    let turn_deg = s.turn_deg.unwrap_or(0.0);
    if !(turn_deg.is_finite() && turn_deg.abs() <= 720.0) {
        bail!("{}: turn_deg must be within ±720°", at.key("turn_deg"));
    }
    let stance_fraction = s.stance_fraction.unwrap_or(0.4);
    if !(0.1..=0.8).contains(&stance_fraction) {
        bail!(
            "{}: stance_fraction must be in [0.1, 0.8] of the stride",
            at.key("stance_fraction")
        );
    }
    let lift_m = s.lift_m.unwrap_or(0.15);
    if !(0.0..=0.5).contains(&lift_m) {
        bail!("{}: lift_m must be in [0, 0.5] m", at.key("lift_m"));
    }
    let pitch_deg = s.pitch_deg.unwrap_or(30.0);
    if !(pitch_deg.is_finite() && pitch_deg.abs() <= 80.0) {
        bail!("{}: pitch_deg must be within ±80°", at.key("pitch_deg"));
    }
    Ok(Motion::Foot {
        strides,
        stride_m,
        turn_deg,
        stance_fraction,
        lift_m,
        pitch_deg,
    })
}

/// A rate table's turn, checked: a rate a table turns at, and ramps that fit the segment.
fn spin_motion(at: &TablePlace, s: &FileSegment) -> Result<Motion> {
    let rate_dps = s
        .rate_dps
        .ok_or_else(|| anyhow!("{at}: a spin needs rate_dps (°/s about the vertical)"))?;
    if !(rate_dps.is_finite() && rate_dps.abs() <= 2000.0) {
        bail!("{}: rate_dps must be within ±2000 °/s", at.key("rate_dps"));
    }
    let ramp_s = s.ramp_s.unwrap_or(1.0);
    if !(ramp_s > 0.0 && 2.0 * ramp_s < s.duration_s) {
        bail!(
            "{}: ramp_s must be positive and leave a steady turn (under half of duration_s)",
            at.key(if s.ramp_s.is_some() {
                "ramp_s"
            } else {
                "duration_s"
            })
        );
    }
    Ok(Motion::Spin { rate_dps, ramp_s })
}

/// The amplitude and period a periodic motion needs, checked.
fn periodic(
    at: &TablePlace,
    what: &str,
    amplitude_deg: Option<f64>,
    period_s: Option<f64>,
) -> Result<(f64, f64)> {
    let amplitude_deg = amplitude_deg.ok_or_else(|| anyhow!("{at}: {what} needs amplitude_deg"))?;
    let period_s = period_s.ok_or_else(|| anyhow!("{at}: {what} needs period_s"))?;
    if !(amplitude_deg.is_finite() && amplitude_deg.abs() <= 180.0) {
        bail!(
            "{}: amplitude_deg must be within ±180°",
            at.key("amplitude_deg")
        );
    }
    if !(period_s > 0.0 && period_s.is_finite()) {
        bail!(
            "{}: period_s must be a positive number of seconds",
            at.key("period_s")
        );
    }
    Ok((amplitude_deg, period_s))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_list_of_names_is_the_list_of_files() {
        assert!(BUILTIN.iter().map(|b| b.0).eq(SCENARIO_NAMES));
    }

    #[test]
    fn every_builtin_file_parses() {
        for name in SCENARIO_NAMES {
            let s = parse(builtin_text(name).unwrap(), name).unwrap();
            assert_eq!(s.name, name);
            assert!(!s.description.is_empty());
        }
    }

    fn error(text: &str) -> String {
        format!("{:#}", parse(text, "mine.toml").unwrap_err())
    }

    const HEAD: &str =
        "name = \"x\"\n\n[[segment]]\nlabel = \"a\"\nduration_s = 1.0\nmotion = \"hold\"\n\n";

    #[test]
    fn mistakes_name_the_file_the_line_and_the_field() {
        // Line 8 is the second segment's header; a refused value is reported at its own line
        // (10), a missing one at the header.
        let e = error(&format!(
            "{HEAD}[[segment]]\nlabel = \"b\"\nduration_s = -2\nmotion = \"hold\"\n"
        ));
        assert!(
            e.starts_with("mine.toml:10: segment 'b': duration_s must be a positive"),
            "{e}"
        );
        let e = error(&format!(
            "{HEAD}[[segment]]\nlabel = \"b\"\nduration_s = 2\nmotion = \"swing\"\naxis = \"bank\"\nperiod_s = 2\n"
        ));
        assert!(
            e.starts_with("mine.toml:8: segment 'b': a swing needs amplitude_deg"),
            "{e}"
        );
        let e = error(&format!(
            "{HEAD}[[segment]]\nlabel = \"b\"\nduration_s = 2\nmotion = \"hold\"\nperiod_s = 2\n"
        ));
        assert!(
            e.starts_with("mine.toml:12:")
                && e.contains("period_s does not belong to motion = \"hold\""),
            "{e}"
        );
        // The parser's own errors carry the line of the offending value.
        let e = error(&format!(
            "{HEAD}[[segment]]\nlabel = \"b\"\nduration_s = \"long\"\nmotion = \"hold\"\n"
        ));
        assert!(e.starts_with("mine.toml:10:"), "{e}");
        let e = error(&format!(
            "{HEAD}[[segment]]\nlabel = \"b\"\nduration_s = 2\nmotion = \"jump\"\n"
        ));
        assert!(e.starts_with("mine.toml:11:") && e.contains("jump"), "{e}");
        let e = error(&format!(
            "{HEAD}[[segment]]\nlabel = \"b\"\nduraton_s = 2\nmotion = \"hold\"\n"
        ));
        assert!(e.contains("duraton_s"), "{e}");
        let e = error(&format!(
            "{HEAD}[[segment]]\nlabel = \"b\"\nduration_s = 2\nmotion = \"hold\"\ncommands = [\"launch\"]\n"
        ));
        assert!(
            e.starts_with("mine.toml:12:") && e.contains("launch"),
            "{e}"
        );
    }

    #[test]
    fn omitted_move_to_fields_keep_their_values() {
        let text = format!(
            "{HEAD}[[segment]]\nlabel = \"turn\"\nduration_s = 2\nmotion = \"move_to\"\nheading_deg = 90\n\n\
             [[segment]]\nlabel = \"slide\"\nduration_s = 2\nmotion = \"move_to\"\nposition_m = [1, 2, 0]\n"
        );
        let s = parse(&text, "x").unwrap();
        let end = s.pose_at(10.0);
        assert!((end.angles.heading_rad.to_degrees() - 90.0).abs() < 1e-9);
        assert!((end.position_world_m - nalgebra::Vector3::new(1.0, 2.0, 0.0)).norm() < 1e-12);
    }
}
