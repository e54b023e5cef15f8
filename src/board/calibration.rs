//! A board unit's calibration, stored in its board file (the seed's "factory calibration"
//! kept with the platform, §7.3.3): what `lowcost-ins calibrate` fits and the navigation's
//! sensor model applies after the nominal ticks → SI conversion.
//!
//! Per triad (accelerometers, gyros): `true = correction · (raw − zero_offset)`, where raw is
//! the nominal reading and `correction` undoes the sensitivity errors and the axes'
//! misalignment at once (its diagonal ≈ 1/(1 + sensitivity error), its off-diagonal terms the
//! axes' tilts). Per channel, a temperature model of the zero offset: a polynomial in
//! (T − 25 °C) plus a term in the board temperature's rate of change (the ENC03's, seed §6.5).
//!
//! In the file the tables `[calibration.accel]`, `[calibration.gyro]` and
//! `[calibration.temperature.<channel>]` follow a marker line that `calibrate` writes; what
//! stands before it is the board's description, whose hash (`board_hash`) every table records:
//! a calibration fitted on one board description is refused on another. Figures are in the
//! board file's units (g, °/s), each with its uncertainty and the recording it came from.

use crate::board::{CHANNELS, Channel};
use crate::recording::BoardRef;
use anyhow::{Result, bail};
use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;
use std::collections::BTreeMap;

/// The line after which a board file holds its calibration (written by `calibrate`).
pub const MARKER: &str =
    "# ==== calibration of this board unit (written by `lowcost-ins calibrate`) ====";

/// What `with_table` puts between a board's description and the marker.
const SEPARATOR: &str = "\n\n";

/// The description part of a board file's text: everything before the calibration marker,
/// byte for byte as the file was before `calibrate` added to it (line endings, trailing
/// newline or none).
pub fn description_text(text: &str) -> &str {
    match text.find(MARKER) {
        Some(at) => {
            let before = &text[..at];
            before.strip_suffix(SEPARATOR).unwrap_or(before)
        }
        None => text,
    }
}

/// The hash of a board file's description part (what recordings name): for a file without
/// calibration tables, the hash of its whole text.
pub fn description_hash(text: &str) -> String {
    BoardRef::from_toml("", description_text(text)).toml_hash
}

/// Whether a recording's board hash names this board file: its description (what a
/// recording made before the calibration names) or its whole text (one made with it).
pub fn names_board(recorded_hash: &str, text: &str) -> bool {
    recorded_hash == description_hash(text)
        || recorded_hash == BoardRef::from_toml("", text).toml_hash
}

/// One triad's fitted model, SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriadCalibration {
    pub zero_offset_si: Vector3<f64>,
    pub correction: Matrix3<f64>,
    /// The board temperature the zero offsets were found at, °C (None: no temperature
    /// channel), for a temperature model to start from.
    pub temp_c: Option<f64>,
}

impl TriadCalibration {
    pub fn identity() -> Self {
        Self {
            zero_offset_si: Vector3::zeros(),
            correction: Matrix3::identity(),
            temp_c: None,
        }
    }

    /// The corrected vector of a nominal reading.
    pub fn apply(&self, raw_si: &Vector3<f64>) -> Vector3<f64> {
        self.correction * (raw_si - self.zero_offset_si)
    }
}

/// One channel's zero offset against temperature, SI.
#[derive(Debug, Clone, PartialEq)]
pub struct TemperatureModel {
    /// Coefficients of (T − 25 °C)ᵏ, k = 0, 1, …: SI unit per °Cᵏ, T the sensor's own
    /// temperature (below).
    pub coefficients_si: Vec<f64>,
    /// Per °C/s of the board temperature's rate of change.
    pub rate_coefficient_si_per_c_s: f64,
    /// The sensor's own temperature follows the board's (the temperature channel's) through
    /// a first-order lag of this time constant, s; 0: none. A part with a large thermal mass
    /// (the ENV05: "hold each temperature ~400 s", seed §6.5) trails the board by minutes
    /// after a step, which a dT/dt term follows only on a steady ramp ([`ThermalLag`]).
    pub lag_s: f64,
}

impl TemperatureModel {
    /// The zero offset at the sensor's temperature `temp_c` (the board's through
    /// [`ThermalLag`]) while the board's changes at `rate_c_s`.
    pub fn zero_si(&self, temp_c: f64, rate_c_s: f64) -> f64 {
        let x = temp_c - crate::source::sim::errors::TEMP_REFERENCE_C;
        self.coefficients_si
            .iter()
            .rev()
            .fold(0.0, |acc, &c| acc * x + c)
            + self.rate_coefficient_si_per_c_s * rate_c_s
    }
}

/// A sensor's own temperature from the board's: a first-order lag of time constant `lag_s`,
/// stepped exactly over each interval (`x ← x + (1 − e^(−dt/τ))·(T − x)`), started at the
/// first reading (a board at rest long enough to be settled) — causal, as the navigation
/// needs it, and the same in the fit (`calibrate::temperature`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ThermalLag {
    state: Option<(f64, f64)>,
}

impl ThermalLag {
    /// Add the board temperature read at `t_s`; the sensor's temperature after it, °C. A
    /// non-finite reading leaves the state as it was.
    pub fn update(&mut self, t_s: f64, temp_c: f64, lag_s: f64) -> f64 {
        if !temp_c.is_finite() {
            return self.state.map_or(temp_c, |(_, x)| x);
        }
        let x = match self.state {
            Some((t_last, x)) if lag_s > 0.0 => {
                let dt = (t_s - t_last).max(0.0);
                x + (1.0 - (-dt / lag_s).exp()) * (temp_c - x)
            }
            _ => temp_c,
        };
        self.state = Some((t_s, x));
        x
    }
}

/// The board temperature's rate of change, estimated causally from the noisy, quantised
/// temperature channel: two cascaded exponential smoothers of time constant τ, whose
/// difference over τ is the slope of a ramp (the first lags a ramp by τ·rate, the second by
/// 2τ·rate). τ = 20 s (chosen): the AD780's 0.02 °C/√Hz then gives about 2·10⁻⁴ °C/s of rate
/// noise — 0.01 °/s on the ENC03's 1 (°/s)/(°C/min), a tenth of its bias instability — at
/// the price of a lag of about 2τ (a τ of 2 s follows a chamber's swings better, but its
/// 0.3 °/s of noise on the ENC03 would integrate to degrees a minute at rest). The fit finds
/// the coefficient from a centred, lag-free slope (`calibrate::temperature`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TemperatureRate {
    state: Option<(f64, f64, f64)>,
}

/// τ of [`TemperatureRate`], s.
pub const TEMPERATURE_RATE_TAU_S: f64 = 20.0;

impl TemperatureRate {
    /// Add a reading at `t_s`; the rate estimate after it, °C/s (0 at the first).
    pub fn update(&mut self, t_s: f64, temp_c: f64) -> f64 {
        if !temp_c.is_finite() {
            return self.rate_c_s();
        }
        let Some((t_last, e1, e2)) = self.state else {
            self.state = Some((t_s, temp_c, temp_c));
            return 0.0;
        };
        let dt = (t_s - t_last).max(0.0);
        let a = 1.0 - (-dt / TEMPERATURE_RATE_TAU_S).exp();
        let e1 = e1 + a * (temp_c - e1);
        let e2 = e2 + a * (e1 - e2);
        self.state = Some((t_s, e1, e2));
        self.rate_c_s()
    }

    pub fn rate_c_s(&self) -> f64 {
        self.state
            .map_or(0.0, |(_, e1, e2)| (e1 - e2) / TEMPERATURE_RATE_TAU_S)
    }
}

/// The longest thermal lag a board file may give a sensor, s: an hour, beyond any part
/// on a small board (the ENV05's is minutes).
pub const MAX_LAG_S: f64 = 3600.0;

/// What a board file's calibration holds.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Calibration {
    pub accel: Option<TriadCalibration>,
    pub gyro: Option<TriadCalibration>,
    /// By record order (ax … wz); the temperature channel has none.
    pub temperature: [Option<TemperatureModel>; 6],
    /// The simulated unit (seed) the calibration was fitted on, if it was.
    pub sim_seed: Option<u64>,
}

impl Calibration {
    /// Refuse a calibrated board where many simulated units run on it (`drift`, `accuracy`):
    /// a calibration belongs to one unit, and applied to the others it would be wrong for
    /// each of them.
    pub fn refuse_for_many_units(&self, command: &str) -> Result<()> {
        if self.is_empty() {
            return Ok(());
        }
        bail!(
            "the board file holds a calibration of one unit, and `{command}` simulates many: \
             pass the board without its calibration tables (`calibrate check` calibrates each \
             unit it simulates)"
        )
    }

    pub fn is_empty(&self) -> bool {
        self.accel.is_none() && self.gyro.is_none() && self.temperature.iter().all(Option::is_none)
    }

    /// Whether any channel's model uses the temperature's rate of change.
    pub fn uses_temperature_rate(&self) -> bool {
        self.temperature
            .iter()
            .flatten()
            .any(|m| m.rate_coefficient_si_per_c_s != 0.0)
    }
}

/// Where a fit came from, as each table records it.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct FileProvenance {
    pub fitted_from: String,
    pub board_hash: String,
    /// The simulator's seed, for a simulated unit.
    pub sim_seed: Option<u64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileTriad {
    #[serde(flatten)]
    provenance: FileProvenance,
    zero_offset: [f64; 3],
    #[allow(dead_code)] // recorded for the reader; the navigation uses the values
    zero_offset_sigma: [f64; 3],
    correction: [[f64; 3]; 3],
    #[allow(dead_code)]
    correction_sigma: [[f64; 3]; 3],
    /// Mean board temperature of the recording, °C (absent without a temperature channel).
    temperature_c: Option<f64>,
    #[allow(dead_code)]
    residual_rms: f64,
    #[allow(dead_code)]
    windows: u32,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileTemperature {
    #[serde(flatten)]
    provenance: FileProvenance,
    /// Coefficients of (T − 25 °C)ᵏ, lowest first, in the part's unit per °Cᵏ.
    coefficients: Vec<f64>,
    #[allow(dead_code)]
    coefficients_sigma: Vec<f64>,
    /// Part's unit per (°C/min).
    #[serde(default)]
    rate_coefficient: f64,
    /// The sensor's thermal lag behind the board temperature, s (files written before it
    /// was fitted have none: 0).
    #[serde(default)]
    lag_s: f64,
    #[allow(dead_code)]
    held_out_rms: f64,
    #[allow(dead_code)]
    uncompensated_rms: f64,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileCalibration {
    accel: Option<FileTriad>,
    gyro: Option<FileTriad>,
    #[serde(default)]
    temperature: BTreeMap<String, FileTemperature>,
}

impl FileCalibration {
    /// Into SI, checked against the description it sits in (`text`, the whole file).
    pub(crate) fn into_calibration(self, text: &str, file: &str) -> Result<Calibration> {
        self.into_calibration_for(&description_hash(text), file)
    }

    fn into_calibration_for(self, hash: &str, file: &str) -> Result<Calibration> {
        let mut seeds = Vec::new();
        let mut check = |table: &str, p: &FileProvenance| -> Result<()> {
            if p.board_hash == SI_SOURCE_HASH && hash != SI_SOURCE_HASH {
                bail!(
                    "{file}: [calibration.{table}] was fitted on an IMU in SI units ('{}'): \
                     apply it with `import`/`serial --calibration FILE`, not to a board's ticks",
                    p.fitted_from
                );
            }
            if p.board_hash != hash {
                bail!(
                    "{file}: [calibration.{table}] was fitted on the board description {} \
                     ('{}'), but this file's description is {hash}: the board changed after \
                     the calibration — fit it again (`lowcost-ins calibrate`)",
                    p.board_hash,
                    p.fitted_from
                );
            }
            seeds.push((table.to_string(), p.sim_seed));
            Ok(())
        };
        let g = crate::consts::STANDARD_GRAVITY_M_S2;
        let deg = std::f64::consts::PI / 180.0;
        let triad = |t: &FileTriad, si: f64| -> Result<TriadCalibration> {
            let c = Matrix3::from_fn(|i, j| t.correction[i][j]);
            let finite =
                t.zero_offset.iter().all(|v| v.is_finite()) && c.iter().all(|v| v.is_finite());
            if !finite || c.determinant().abs() < 0.5 {
                bail!("{file}: a calibration's correction must be finite and near the identity");
            }
            Ok(TriadCalibration {
                zero_offset_si: Vector3::from(t.zero_offset) * si,
                correction: c,
                temp_c: t.temperature_c.filter(|t| t.is_finite()),
            })
        };
        let mut cal = Calibration::default();
        if let Some(t) = &self.accel {
            check("accel", &t.provenance)?;
            cal.accel = Some(triad(t, g)?);
        }
        if let Some(t) = &self.gyro {
            check("gyro", &t.provenance)?;
            cal.gyro = Some(triad(t, deg)?);
        }
        for (name, t) in &self.temperature {
            let Some(ch) = CHANNELS
                .iter()
                .copied()
                .find(|c| c.name() == name && *c != Channel::Temp)
            else {
                bail!(
                    "{file}: [calibration.temperature.{name}]: no such motion channel (ax, ay, az, wx, wy, wz)"
                );
            };
            check(&format!("temperature.{name}"), &t.provenance)?;
            let si = if ch.index() < 3 { g } else { deg };
            if t.coefficients.is_empty() || t.coefficients.iter().any(|c| !c.is_finite()) {
                bail!("{file}: [calibration.temperature.{name}] needs finite coefficients");
            }
            if !(t.lag_s.is_finite() && (0.0..=MAX_LAG_S).contains(&t.lag_s)) {
                bail!(
                    "{file}: [calibration.temperature.{name}] lag_s = {} is not a thermal lag \
                     (0 to {MAX_LAG_S} s)",
                    t.lag_s
                );
            }
            // Per °C/min in the file; per °C/s inside.
            cal.temperature[ch.index()] = Some(TemperatureModel {
                coefficients_si: t.coefficients.iter().map(|c| c * si).collect(),
                rate_coefficient_si_per_c_s: t.rate_coefficient * si * 60.0,
                lag_s: t.lag_s,
            });
        }
        // One unit per file: tables from different simulated units would mix two boards.
        let mut units = seeds.iter().map(|(_, s)| *s);
        if let Some(first) = units.next()
            && units.any(|s| s != first)
        {
            bail!(
                "{file}: the calibration tables come from different units: {}",
                seeds
                    .iter()
                    .map(|(t, s)| format!(
                        "{t} from {}",
                        s.map_or("a recording".to_string(), |s| format!("seed {s}"))
                    ))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        cal.sim_seed = seeds.first().and_then(|(_, s)| *s);
        Ok(cal)
    }
}

/// What the tables of an IMU in SI units (an imported log, a serial IMU) record as their
/// board: such a source has no board description, and its calibration file holds the tables
/// alone.
pub const SI_SOURCE_HASH: &str = "none: an IMU in SI units";

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SiCalibrationFile {
    calibration: FileCalibration,
}

/// Read the calibration of an IMU in SI units (`import`/`serial --calibration FILE`): a file
/// of calibration tables alone, as `calibrate … --board-out` writes for such a source.
pub fn load_si_calibration(path: &std::path::Path) -> Result<Calibration> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| anyhow::anyhow!("cannot read calibration file {name}: {e}"))?;
    if !description_text(&text).trim().is_empty() {
        bail!(
            "{name} is a board file: its calibration is read with --board (for the ticks of that \
             board); --calibration takes the tables `calibrate` writes for an IMU in SI units"
        );
    }
    let file: SiCalibrationFile = crate::toml_file::parse(&text, &name)?;
    file.calibration.into_calibration_for(SI_SOURCE_HASH, &name)
}

/// Format a float for the file: enough digits to round-trip what a fit can tell.
pub fn num(v: f64) -> String {
    format!("{v:.6e}")
}

/// `[a, b, c]`.
pub fn list(values: &[f64]) -> String {
    format!(
        "[{}]",
        values
            .iter()
            .map(|&v| num(v))
            .collect::<Vec<_>>()
            .join(", ")
    )
}

/// Replace (or add) one calibration table in a board file's text: the description stays as
/// it is, the marker follows it, then the other tables as they were and this one.
pub fn with_table(text: &str, table: &str, body: &str) -> String {
    let description = description_text(text);
    let old = text.find(MARKER).map_or("", |at| &text[at..]);
    // A table header: `[name]` alone on its line (spaces and a comment allowed), not the
    // line of a multi-line array.
    let header_of = |line: &str| {
        let code = line.split('#').next().unwrap_or("").trim();
        (code.starts_with('[') && code.ends_with(']') && !code.contains(','))
            .then(|| code.replace(' ', ""))
    };
    let header = format!("[{table}]");
    // Split the calibration part into tables (each from its header to the next header).
    let mut kept = String::new();
    let mut skipping = false;
    for line in old.lines() {
        if line.starts_with(MARKER) {
            continue;
        }
        if let Some(h) = header_of(line) {
            skipping = h == header;
        }
        if !skipping {
            kept.push_str(line);
            kept.push('\n');
        }
    }
    let mut out = description.to_string();
    out.push_str(SEPARATOR);
    out.push_str(MARKER);
    out.push('\n');
    let kept = kept.trim();
    if !kept.is_empty() {
        out.push('\n');
        out.push_str(kept);
        out.push('\n');
    }
    out.push('\n');
    out.push_str(&header);
    out.push('\n');
    out.push_str(body.trim_end());
    out.push('\n');
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_is_replaced_and_the_description_kept() {
        let base = "[board]\nname = \"x\"\n";
        let one = with_table(base, "calibration.accel", "a = 1\n");
        assert!(one.starts_with(base.trim_end()));
        assert_eq!(description_text(&one).trim_end(), base.trim_end());
        let two = with_table(&one, "calibration.gyro", "b = 2\n");
        let three = with_table(&two, "calibration.accel", "a = 3\n");
        assert!(three.contains("[calibration.gyro]\nb = 2"), "{three}");
        assert!(three.contains("[calibration.accel]\na = 3"), "{three}");
        assert!(!three.contains("a = 1"), "{three}");
        assert_eq!(three.matches(MARKER).count(), 1);
        assert_eq!(description_hash(&three), description_hash(base));
        // A header written loosely is still the same table.
        let loose = three.replace("[calibration.accel]", "[ calibration.accel ]  # mine");
        let four = with_table(&loose, "calibration.accel", "a = 4\n");
        assert_eq!(four.matches("calibration.accel").count(), 1, "{four}");
    }

    #[test]
    fn the_description_stays_byte_for_byte_whatever_its_line_endings() {
        for base in [
            "[board]\nname = \"x\"",
            "[board]\r\nname = \"x\"\r\n",
            "[board]\nname = \"x\"\n\n\n",
        ] {
            let one = with_table(base, "calibration.gyro", "b = 1\n");
            let two = with_table(&one, "calibration.accel", "a = 1\n");
            assert_eq!(description_text(&two), base);
            assert_eq!(
                description_hash(&two),
                BoardRef::from_toml("", base).toml_hash
            );
            assert!(names_board(&BoardRef::from_toml("", base).toml_hash, &two));
        }
    }

    #[test]
    fn a_calibration_table_with_an_unknown_field_is_refused_at_its_line() {
        let base = crate::board::description::SEED_BOARD_TOML;
        let body = format!(
            "fitted_from = \"x\"\nboard_hash = \"{}\"\nzero_offset = [0.0, 0.0, 0.0]\nzero_offset_sigma = [0.0, 0.0, 0.0]\ncorrection = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\ncorrection_sigma = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]\nresidual_rms = 0.0\nwindows = 10\n",
            description_hash(base)
        );
        let good = with_table(base, "calibration.accel", &body);
        let cal = crate::board::BoardDescription::parse(&good, "cal.toml").unwrap();
        assert!(cal.spec.calibration.accel.is_some());
        let bad = with_table(base, "calibration.accel", &format!("{body}scale = 1.0\n"));
        let e = crate::board::BoardDescription::parse(&bad, "cal.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("cal.toml:") && e.contains("unknown field"),
            "{e}"
        );
        let missing = with_table(
            base,
            "calibration.accel",
            &body.replace("windows = 10\n", ""),
        );
        let e = crate::board::BoardDescription::parse(&missing, "cal.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("windows"), "{e}");
    }

    #[test]
    fn a_temperature_table_reads_its_lag_and_refuses_one_that_is_no_lag() {
        let base = crate::board::description::SEED_BOARD_TOML;
        let body = |lag: &str| {
            format!(
                "fitted_from = \"x\"\nboard_hash = \"{}\"\ncoefficients = [0.0, 0.01]\ncoefficients_sigma = [0.0, 0.0]\nrate_coefficient = 0.0\n{lag}held_out_rms = 0.0\nuncompensated_rms = 0.0\n",
                description_hash(base)
            )
        };
        let parse = |lag: &str| {
            let text = with_table(base, "calibration.temperature.wz", &body(lag));
            crate::board::BoardDescription::parse(&text, "cal.toml")
        };
        let lag_of = |lag: &str| {
            parse(lag).unwrap().spec.calibration.temperature[5]
                .clone()
                .unwrap()
                .lag_s
        };
        assert_eq!(lag_of("lag_s = 98.5\n"), 98.5);
        // A table written before the lag was fitted has none.
        assert_eq!(lag_of(""), 0.0);
        for bad in ["lag_s = -5.0\n", "lag_s = 1e9\n", "lag_s = nan\n"] {
            let e = parse(bad).unwrap_err().to_string();
            assert!(
                e.contains("lag_s") && e.contains("temperature.wz"),
                "{bad}: {e}"
            );
        }
    }

    #[test]
    fn a_temperature_model_is_a_polynomial_about_25_c_plus_a_rate_term() {
        let m = TemperatureModel {
            coefficients_si: vec![1.0, 0.5, 0.25],
            rate_coefficient_si_per_c_s: 10.0,
            lag_s: 0.0,
        };
        // x = 2: 1 + 1 + 1 = 3, plus 10·0.1.
        assert!((m.zero_si(27.0, 0.1) - 4.0).abs() < 1e-12);
    }

    #[test]
    fn a_thermal_lag_trails_a_step_by_its_time_constant_and_none_follows_at_once() {
        let mut lag = ThermalLag::default();
        assert_eq!(lag.update(0.0, 20.0, 100.0), 20.0);
        // A 10 °C step: 1 − 1/e of it after one time constant, in steps of any size.
        let mut x = 0.0;
        for k in 1..=40 {
            x = lag.update(2.5 * f64::from(k), 30.0, 100.0);
        }
        assert!(
            (x - (30.0 - 10.0 / std::f64::consts::E)).abs() < 1e-9,
            "{x}"
        );
        // A lost reading holds it.
        assert_eq!(lag.update(101.0, f64::NAN, 100.0), x);
        let mut none = ThermalLag::default();
        none.update(0.0, 20.0, 0.0);
        assert_eq!(none.update(1.0, 30.0, 0.0), 30.0);
    }
}
