//! The board description file (`assets/board.toml`): the analog chain of every channel and the
//! error figures of every part, in the datasheets' units, read into the SI structures the
//! program uses. The seed's board is built in (the file is embedded at compile time); a user's
//! board is read with `--board FILE`.
//!
//! Two kinds of board: the seed's analog one (sensors, amplifiers, a DAQ converter: the
//! channel's `sensitivity_mv` and `gain`, the board's `adc_*`) and a digital IMU whose parts
//! deliver two's-complement words (`[board] digital_bits`, the channel's `lsb_per_unit`: a
//! datasheet's sensitivity at the chosen range). A digital board is read into the same
//! [`BoardSpec`]: its word is the code of a virtual converter of one "volt" per LSB whose
//! working point is mid-scale, so the ticks are the word in offset binary (word + 2ⁿ⁻¹) and
//! everything downstream — recordings, the sensor model, the simulator — stays one path.
//!
//! Built-in boards ([`BUILTIN_BOARDS`]): `seed` (`assets/board.toml`) and `icm42688`
//! (`assets/boards/icm42688.toml`, a consumer 6-axis IMU for the foot-mounted walk).
//!
//! A mistake in a file is reported with the file, the line and the field: TOML syntax and
//! unknown or missing fields by the parser, impossible values (a zero gain, a cut-off above
//! what the DAQ can sample) by the checks here.

use super::adc::Adc;
use super::channel::{BoardSpec, CHANNEL_COUNT, CHANNELS, Channel, ChannelSpec};
use crate::consts::STANDARD_GRAVITY_M_S2;
use crate::toml_file::TomlFile;
use anyhow::{Result, anyhow, bail};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The seed's board, as shipped.
pub const SEED_BOARD_TOML: &str = include_str!("../../assets/board.toml");
const SEED_BOARD_NAME: &str = "assets/board.toml";

/// The built-in boards: (name for `--board` and a scenario's `board`, file, text).
pub const BUILTIN_BOARDS: [(&str, &str, &str); 2] = [
    ("seed", SEED_BOARD_NAME, SEED_BOARD_TOML),
    (
        "icm42688",
        "assets/boards/icm42688.toml",
        include_str!("../../assets/boards/icm42688.toml"),
    ),
];

/// Ticks are `u16`: a converter or a digital word wider than 16 bit does not fit a record.
const MAX_BITS: u32 = 16;

/// What a part measures; sets the units of its figures in the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PartKind {
    /// Figures in g.
    Accelerometer,
    /// Figures in °/s.
    Gyro,
    /// Figures in °C.
    Temperature,
}

impl PartKind {
    /// The kind in a sentence: "an accelerometer", "a gyro", "a temperature sensor".
    pub fn with_article(self) -> &'static str {
        match self {
            PartKind::Accelerometer => "an accelerometer",
            PartKind::Gyro => "a gyro",
            PartKind::Temperature => "a temperature sensor",
        }
    }
}

impl PartKind {
    /// SI value of one file unit (g → m/s², °/s → rad/s, °C → °C).
    pub fn si_per_unit(self) -> f64 {
        match self {
            PartKind::Accelerometer => STANDARD_GRAVITY_M_S2,
            PartKind::Gyro => std::f64::consts::PI / 180.0,
            PartKind::Temperature => 1.0,
        }
    }

    pub fn si_unit(self) -> &'static str {
        match self {
            PartKind::Accelerometer => "m/s²",
            PartKind::Gyro => "rad/s",
            PartKind::Temperature => "°C",
        }
    }
}

/// Error figures of one part, in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PartErrors {
    pub kind: PartKind,
    /// White noise density, SI unit per √Hz.
    pub noise_density_si_per_sqrt_hz: f64,
    /// Zero offset at switch-on drawn uniformly from ± this, SI unit.
    pub zero_offset_max_si: f64,
    /// Sensitivity error drawn uniformly from this range (fraction).
    pub sensitivity_error_range: (f64, f64),
    /// The output saturates beyond ± this, SI unit.
    pub full_scale_si: Option<f64>,
    /// Bias change per °C of the sensor's temperature (from 25 °C), SI unit per °C.
    pub temp_coefficient_si_per_c: f64,
    /// Bias per rate of change of the board temperature, SI unit per (°C/s).
    pub temp_rate_coefficient_si_per_c_s: f64,
    /// The sensor's own temperature lags the board's by this time constant, s (0: none).
    pub thermal_lag_s: f64,
    /// Largest deviation from linear, fraction of full scale.
    pub nonlinearity: f64,
    /// Tilt of the sensitive axis, ± rad (die to package).
    pub misalignment_rad: f64,
    /// Bias instability: stationary σ of the bias wander, SI unit (0: none).
    pub bias_instability_si: f64,
    /// The band of correlation times the wander spreads over (flicker approximation), s.
    pub bias_correlation_s: (f64, f64),
    /// Rate random walk (a random walk of the bias), SI unit per √s.
    pub rate_random_walk_si_per_sqrt_s: f64,
    /// The seed's fitted temperature polynomial of the zero output, if the part has one.
    pub temp_cubic: Option<TempCubic>,
}

/// A zero-output polynomial as the seed fitted it (§6.5, the ENV05): DAQ ticks of the sensor's
/// channel as a polynomial in T, where T is the AD780's TEMP pin read unamplified by the same
/// 12-bit converter (the Test Board of §4.2 recorded it so; Table 1 has no temperature gain).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TempCubic {
    /// Coefficients, highest power first, as printed (ticks per ticksⁿ).
    pub coefficients: [f64; 4],
    /// T in converter ticks at 25 °C, and its change per °C.
    pub input_ticks_at_25c: f64,
    pub input_ticks_per_c: f64,
}

impl TempCubic {
    /// The zero output, in converter ticks of the sensor's channel, at `temp_c`.
    pub fn zero_ticks(&self, temp_c: f64) -> f64 {
        let t = self.input_ticks_at_25c + self.input_ticks_per_c * (temp_c - 25.0);
        self.coefficients.iter().fold(0.0, |acc, &c| acc * t + c)
    }
}

/// A whole board: the analog chain and the parts' error figures.
#[derive(Debug, Clone, PartialEq)]
pub struct BoardDescription {
    pub name: String,
    pub spec: BoardSpec,
    pub parts: BTreeMap<String, PartErrors>,
    /// Tilt of every sensor's axis from mounting the package on the board, ± rad.
    pub board_misalignment_rad: f64,
    /// The parts deliver digital words (`[board] digital_bits`), not voltages.
    digital: bool,
    /// Where the GPS antenna sits in the body frame (x right, y forward, z up), m: the lever
    /// arm between the fixes and the IMU (`[mounting] gps_antenna_body_m`; zero without).
    pub gps_antenna_body_m: nalgebra::Vector3<f64>,
}

/// The converter a board's ticks come from.
struct Converter {
    adc: Adc,
    working_point_v: f64,
    digital: bool,
}

/// The `[board]` table's converter: the DAQ of an analog board, or the virtual one of a
/// digital board (one "volt" per LSB, the working point mid-scale).
fn converter(b: &FileBoard, board_at: &dyn Fn(&str) -> String) -> Result<Converter> {
    let bits_ok = |bits: u32| (8..=MAX_BITS).contains(&bits);
    if let Some(bits) = b.digital_bits {
        let analog = [
            ("working_point_v", b.working_point_v.is_some()),
            ("adc_full_scale_v", b.adc_full_scale_v.is_some()),
            ("adc_bits", b.adc_bits.is_some()),
        ];
        if let Some((key, _)) = analog.iter().find(|(_, given)| *given) {
            bail!(
                "{}: [board] {key} is an analog board's; a board with digital_bits has no converter",
                board_at(key)
            );
        }
        if !bits_ok(bits) {
            bail!(
                "{}: [board] digital_bits = {bits} is not an output word width (8–{MAX_BITS})",
                board_at("digital_bits")
            );
        }
        let full_scale_v = f64::from(1u32 << bits);
        return Ok(Converter {
            adc: Adc { full_scale_v, bits },
            working_point_v: full_scale_v / 2.0,
            digital: true,
        });
    }
    let (Some(working_point_v), Some(full_scale_v), Some(bits)) =
        (b.working_point_v, b.adc_full_scale_v, b.adc_bits)
    else {
        let missing = [
            ("working_point_v", b.working_point_v.is_none()),
            ("adc_full_scale_v", b.adc_full_scale_v.is_none()),
            ("adc_bits", b.adc_bits.is_none()),
        ]
        .into_iter()
        .find(|(_, absent)| *absent)
        .map_or("adc_bits", |(k, _)| k);
        bail!(
            "{}: [board] needs {missing} (an analog board), or digital_bits (a digital one)",
            board_at("name")
        );
    };
    if !(full_scale_v > 0.0 && full_scale_v.is_finite()) {
        bail!(
            "{}: [board] adc_full_scale_v must be a positive voltage",
            board_at("adc_full_scale_v")
        );
    }
    if !(working_point_v > 0.0 && working_point_v < full_scale_v) {
        bail!(
            "{}: [board] working_point_v must lie inside the converter's 0–{full_scale_v} V",
            board_at("working_point_v"),
        );
    }
    if !bits_ok(bits) {
        bail!(
            "{}: [board] adc_bits = {bits} is not a converter resolution (8–{MAX_BITS}: ticks are 16 bit)",
            board_at("adc_bits"),
        );
    }
    Ok(Converter {
        adc: Adc { full_scale_v, bits },
        working_point_v,
        digital: false,
    })
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileBoard {
    name: String,
    // An analog board: the converter and the working point the amplifiers shift to.
    working_point_v: Option<f64>,
    adc_full_scale_v: Option<f64>,
    adc_bits: Option<u32>,
    /// A digital board: the width of its parts' two's-complement output words.
    digital_bits: Option<u32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileChannel {
    name: String,
    part: String,
    // Analog: mV per unit at the sensor's output, and the amplifier's gain.
    sensitivity_mv: Option<f64>,
    gain: Option<f64>,
    /// Digital: output word LSB per unit at the range the part is set to.
    lsb_per_unit: Option<f64>,
    filter_cutoff_hz: Option<f64>,
    #[serde(default)]
    value_at_working_point: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FilePart {
    kind: PartKind,
    noise_density: f64,
    zero_offset_max: f64,
    sensitivity_error: [f64; 2],
    full_scale: Option<f64>,
    #[serde(default)]
    temp_coefficient: f64,
    /// Per °C/min.
    #[serde(default)]
    temp_rate_coefficient: f64,
    #[serde(default)]
    thermal_lag_s: f64,
    #[serde(default)]
    nonlinearity: f64,
    #[serde(default)]
    misalignment_deg: f64,
    /// σ of the bias wander, in the part's unit.
    #[serde(default)]
    bias_instability: f64,
    /// [shortest, longest] correlation time of the wander, s.
    #[serde(default)]
    bias_correlation_s: Option<[f64; 2]>,
    /// Part's unit per √s.
    #[serde(default)]
    rate_random_walk: f64,
    #[serde(default)]
    temp_cubic: Option<FileTempCubic>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileTempCubic {
    coefficients: [f64; 4],
    input_mv_at_25c: f64,
    input_mv_per_c: f64,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FileMounting {
    #[serde(default)]
    board_misalignment_deg: f64,
    /// The GPS antenna in the body frame (x right, y forward, z up), m.
    #[serde(default)]
    gps_antenna_body_m: Option<[f64; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    board: FileBoard,
    #[serde(default)]
    mounting: FileMounting,
    channel: Vec<FileChannel>,
    part: BTreeMap<String, FilePart>,
    /// The unit's calibration, after the marker line `calibrate` writes.
    #[serde(default)]
    calibration: Option<super::calibration::FileCalibration>,
}

impl BoardDescription {
    /// The seed's board (the embedded `assets/board.toml`).
    pub fn seed() -> Self {
        // The embedded file is checked by the tests; failing here is a build defect, not input.
        Self::parse(SEED_BOARD_TOML, SEED_BOARD_NAME)
            .expect("the embedded assets/board.toml is valid")
    }

    /// A built-in board by name (see [`BUILTIN_BOARDS`]), with its text.
    pub fn builtin(name: &str) -> Option<(Self, &'static str)> {
        let &(_, file, text) = BUILTIN_BOARDS.iter().find(|(n, _, _)| *n == name)?;
        // The embedded files are checked by the tests; failing here is a build defect.
        Some((
            Self::parse(text, file).expect("the embedded board files are valid"),
            text,
        ))
    }

    /// Read a board description file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| anyhow!("cannot read board file {}: {e}", path.display()))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parse a description; `name` is used in error messages.
    pub fn parse(text: &str, name: &str) -> Result<Self> {
        let doc = TomlFile::parse(text, name)?;
        let file: File = doc.deserialize()?;
        let b = &file.board;
        // A refused value is reported at its own line (the key inside its table).
        let board = doc.table(&["board"], "");
        let board_at = |key: &str| board.key_line(key);
        let converter = converter(b, &board_at)?;
        if file.channel.len() != CHANNEL_COUNT {
            bail!(
                "{name}: {} [[channel]] tables, the DAQ record has {CHANNEL_COUNT} (ax, ay, az, wx, wy, wz, T)",
                file.channel.len()
            );
        }
        let mut parts = BTreeMap::new();
        for (part_name, p) in &file.part {
            let place = doc.table(&["part", part_name], format!("part {part_name}"));
            let here = |key: &str| place.key(key);
            let si = p.kind.si_per_unit();
            if !(p.noise_density >= 0.0 && p.zero_offset_max >= 0.0) {
                let key = if p.noise_density >= 0.0 {
                    "zero_offset_max"
                } else {
                    "noise_density"
                };
                bail!(
                    "{}: noise_density and zero_offset_max must be ≥ 0",
                    here(key)
                );
            }
            let [lo, hi] = p.sensitivity_error;
            if !(lo <= hi && lo > -1.0) {
                bail!(
                    "{}: sensitivity_error must be [low, high] with −1 < low ≤ high",
                    here("sensitivity_error")
                );
            }
            if p.full_scale.is_some_and(|f| f <= 0.0 || !f.is_finite()) {
                bail!("{}: full_scale must be positive", here("full_scale"));
            }
            if !(p.temp_coefficient.is_finite() && p.temp_rate_coefficient.is_finite()) {
                let key = if p.temp_coefficient.is_finite() {
                    "temp_rate_coefficient"
                } else {
                    "temp_coefficient"
                };
                bail!(
                    "{}: temperature coefficients must be finite numbers",
                    here(key)
                );
            }
            if !(p.thermal_lag_s >= 0.0 && p.thermal_lag_s.is_finite()) {
                bail!("{}: thermal_lag_s must be ≥ 0", here("thermal_lag_s"));
            }
            if !(0.0..0.3).contains(&p.nonlinearity) {
                bail!(
                    "{}: nonlinearity must be a fraction of full scale in [0, 0.3)",
                    here("nonlinearity")
                );
            }
            if p.nonlinearity > 0.0 && p.full_scale.is_none() {
                bail!("{}: nonlinearity needs full_scale", here("nonlinearity"));
            }
            if !(0.0..=10.0).contains(&p.misalignment_deg) {
                bail!(
                    "{}: misalignment_deg must be in [0, 10]",
                    here("misalignment_deg")
                );
            }
            if !(p.bias_instability >= 0.0
                && p.bias_instability.is_finite()
                && p.rate_random_walk >= 0.0
                && p.rate_random_walk.is_finite())
            {
                let key = if p.bias_instability >= 0.0 && p.bias_instability.is_finite() {
                    "rate_random_walk"
                } else {
                    "bias_instability"
                };
                bail!(
                    "{}: bias_instability and rate_random_walk must be ≥ 0",
                    here(key)
                );
            }
            let bias_correlation_s = match p.bias_correlation_s {
                Some([lo, hi]) if lo > 0.0 && lo <= hi && hi.is_finite() => (lo, hi),
                Some(_) => bail!(
                    "{}: bias_correlation_s must be [shortest, longest] with 0 < shortest ≤ longest",
                    here("bias_correlation_s")
                ),
                None if p.bias_instability > 0.0 => {
                    bail!(
                        "{}: bias_instability needs bias_correlation_s",
                        here("bias_instability")
                    )
                }
                None => (1.0, 1.0),
            };
            let temp_cubic = match &p.temp_cubic {
                Some(_) if converter.digital => bail!(
                    "{}: temp_cubic is in converter ticks of an analog board; a digital board has none",
                    here("temp_cubic")
                ),
                Some(c) => {
                    let adc_tick_mv = converter.adc.lsb_v() * 1e3;
                    if !(c.coefficients.iter().all(|v| v.is_finite())
                        && c.input_mv_at_25c.is_finite()
                        && c.input_mv_per_c.is_finite()
                        && c.input_mv_per_c != 0.0)
                    {
                        bail!(
                            "{}: temp_cubic needs finite coefficients and a non-zero input_mv_per_c",
                            here("temp_cubic")
                        );
                    }
                    Some(TempCubic {
                        coefficients: c.coefficients,
                        input_ticks_at_25c: c.input_mv_at_25c / adc_tick_mv,
                        input_ticks_per_c: c.input_mv_per_c / adc_tick_mv,
                    })
                }
                None => None,
            };
            parts.insert(
                part_name.clone(),
                PartErrors {
                    kind: p.kind,
                    noise_density_si_per_sqrt_hz: p.noise_density * si,
                    zero_offset_max_si: p.zero_offset_max * si,
                    sensitivity_error_range: (lo, hi),
                    full_scale_si: p.full_scale.map(|f| f * si),
                    temp_coefficient_si_per_c: p.temp_coefficient * si,
                    temp_rate_coefficient_si_per_c_s: p.temp_rate_coefficient * 60.0 * si,
                    thermal_lag_s: p.thermal_lag_s,
                    nonlinearity: p.nonlinearity,
                    misalignment_rad: p.misalignment_deg.to_radians(),
                    bias_instability_si: p.bias_instability * si,
                    bias_correlation_s,
                    rate_random_walk_si_per_sqrt_s: p.rate_random_walk * si,
                    temp_cubic,
                },
            );
        }
        let mut channels = Vec::with_capacity(CHANNEL_COUNT);
        let channel_tables = doc.array_tables("channel");
        for ((c, table), expected) in file.channel.iter().zip(channel_tables).zip(CHANNELS) {
            let place = doc.value_place(table, format!("channel '{}'", c.name));
            let here = |key: &str| place.key(key);
            if c.name != expected.name() {
                bail!(
                    "{}: channel '{}' where the record has '{}' (order: ax, ay, az, wx, wy, wz, T)",
                    place.key_line("name"),
                    c.name,
                    expected.name()
                );
            }
            let part = parts.get(&c.part).ok_or_else(|| {
                anyhow!(
                    "{}: part '{}' has no [part.{}] table",
                    here("part"),
                    c.part,
                    c.part
                )
            })?;
            // The navigation reads each channel as the record's order says (accelerations,
            // rates, temperature): a part of another kind would be read in the wrong unit.
            let wanted = match expected {
                Channel::Ax | Channel::Ay | Channel::Az => PartKind::Accelerometer,
                Channel::Wx | Channel::Wy | Channel::Wz => PartKind::Gyro,
                Channel::Temp => PartKind::Temperature,
            };
            if part.kind != wanted {
                bail!(
                    "{}: channel '{}' needs {}, but part {} is {}",
                    here("part"),
                    c.name,
                    wanted.with_article(),
                    c.part,
                    part.kind.with_article()
                );
            }
            let si = part.kind.si_per_unit();
            let (sensitivity_v_per_si, gain) = if converter.digital {
                if let Some(key) = [("sensitivity_mv", c.sensitivity_mv), ("gain", c.gain)]
                    .iter()
                    .find_map(|(k, v)| v.map(|_| *k))
                {
                    bail!(
                        "{}: {key} is an analog chain's; a digital board's channel has lsb_per_unit",
                        here(key)
                    );
                }
                let lsb = c.lsb_per_unit.ok_or_else(|| {
                    anyhow!("{place}: a digital board's channel needs lsb_per_unit")
                })?;
                if !(lsb > 0.0 && lsb.is_finite()) {
                    bail!("{}: lsb_per_unit must be positive", here("lsb_per_unit"));
                }
                // One virtual volt per LSB (see the module doc).
                (lsb / si, 1.0)
            } else {
                if c.lsb_per_unit.is_some() {
                    bail!(
                        "{}: lsb_per_unit is a digital board's; an analog channel has sensitivity_mv and gain",
                        here("lsb_per_unit")
                    );
                }
                let (Some(sensitivity_mv), Some(gain)) = (c.sensitivity_mv, c.gain) else {
                    let missing = if c.sensitivity_mv.is_none() {
                        "sensitivity_mv"
                    } else {
                        "gain"
                    };
                    bail!("{place}: an analog channel needs {missing}");
                };
                if !(sensitivity_mv > 0.0 && sensitivity_mv.is_finite()) {
                    bail!(
                        "{}: sensitivity_mv must be positive",
                        here("sensitivity_mv")
                    );
                }
                if !(gain > 0.0 && gain.is_finite()) {
                    bail!("{}: gain must be positive", here("gain"));
                }
                (sensitivity_mv * 1e-3 / si, gain)
            };
            if c.filter_cutoff_hz
                .is_some_and(|f| !(f > 0.0 && f <= 1000.0))
            {
                bail!(
                    "{}: filter_cutoff_hz must be in (0, 1000] Hz",
                    here("filter_cutoff_hz")
                );
            }
            channels.push(ChannelSpec {
                part: c.part.clone(),
                unit: part.kind.si_unit().to_string(),
                sensitivity_v_per_si,
                gain,
                si_at_working_point: c.value_at_working_point * si,
                filter_cutoff_hz: c.filter_cutoff_hz,
            });
        }
        let channels: [ChannelSpec; CHANNEL_COUNT] = channels
            .try_into()
            .map_err(|_| anyhow!("{name}: channel count"))?;
        let calibration = match file.calibration {
            Some(c) => c.into_calibration(text, name)?,
            None => Default::default(),
        };
        let mounting = doc.table(&["mounting"], "");
        Ok(Self {
            name: b.name.clone(),
            spec: BoardSpec {
                channels,
                working_point_v: converter.working_point_v,
                adc: converter.adc,
                calibration,
            },
            parts,
            board_misalignment_rad: {
                let m = file.mounting.board_misalignment_deg;
                if !(0.0..=10.0).contains(&m) {
                    bail!(
                        "{}: [mounting] board_misalignment_deg must be in [0, 10]",
                        mounting.key_line("board_misalignment_deg")
                    );
                }
                m.to_radians()
            },
            digital: converter.digital,
            gps_antenna_body_m: {
                let a = file.mounting.gps_antenna_body_m.unwrap_or([0.0; 3]);
                if !a.iter().all(|v| v.is_finite() && v.abs() <= 50.0) {
                    bail!(
                        "{}: [mounting] gps_antenna_body_m must be three distances within ±50 m",
                        mounting.key_line("gps_antenna_body_m")
                    );
                }
                nalgebra::Vector3::from(a)
            },
        })
    }

    /// Whether the board's parts deliver digital words (no analog chain).
    pub fn is_digital(&self) -> bool {
        self.digital
    }

    /// The error figures of the part on a channel.
    pub fn part_errors(&self, ch: super::Channel) -> &PartErrors {
        // `parse` guarantees every channel's part has a table.
        &self.parts[&self.spec.channel(ch).part]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::board::Channel;
    use crate::toml_file::line_of;

    #[test]
    fn the_shipped_file_is_the_seeds_board() {
        let d = BoardDescription::seed();
        let s = &d.spec;
        assert_eq!(s.working_point_v, 2.5);
        assert_eq!(s.adc.bits, 12);
        let gains: Vec<f64> = CHANNELS.iter().map(|&c| s.channel(c).gain).collect();
        assert_eq!(gains, vec![2.2, 2.2, 2.2, 10.0, 10.0, 1.2, 7.8]);
        assert_eq!(s.channel(Channel::Wz).filter_cutoff_hz, Some(25.0));
        assert_eq!(s.channel(Channel::Temp).filter_cutoff_hz, None);
        assert!((s.si_to_volts(Channel::Az, STANDARD_GRAVITY_M_S2) - 2.72).abs() < 1e-12);
        let env05 = d.part_errors(Channel::Wz);
        assert!((env05.full_scale_si.unwrap().to_degrees() - 80.0).abs() < 1e-9);
    }

    fn broken(from: &str, to: &str) -> String {
        assert!(SEED_BOARD_TOML.contains(from), "{from}");
        let text = SEED_BOARD_TOML.replacen(from, to, 1);
        format!(
            "{:#}",
            BoardDescription::parse(&text, "my.toml").unwrap_err()
        )
    }

    #[test]
    fn mistakes_name_the_file_the_line_and_the_field() {
        let line_of_first =
            |needle: &str| line_of(SEED_BOARD_TOML, SEED_BOARD_TOML.find(needle).unwrap());
        // A zero gain on wz: the message points at that gain's own line.
        let e = broken("gain = 1.2", "gain = 0.0");
        let gain_line = line_of_first("gain = 1.2");
        assert!(
            e.starts_with(&format!("my.toml:{gain_line}: channel 'wz': gain")),
            "{e}"
        );
        // A typo in a field name.
        let e = broken("sensitivity_mv = 0.67", "sensitivity_mV = 0.67");
        assert!(
            e.contains("my.toml:") && e.contains("sensitivity_mV"),
            "{e}"
        );
        // Text where a number belongs.
        let e = broken("gain = 10.0", "gain = \"ten\"");
        assert!(
            e.starts_with(&format!("my.toml:{}", line_of_first("gain = 10.0"))),
            "{e}"
        );
        // A part without its table.
        let e = broken("part = \"ENV05\"", "part = \"ENV06\"");
        assert!(e.contains("part 'ENV06' has no [part.ENV06] table"), "{e}");
        // A part of the wrong kind on a channel, and a converter without a range.
        let e = broken(
            "name = \"ax\"\npart = \"ADXL210\"",
            "name = \"ax\"\npart = \"AD780\"",
        );
        assert!(
            e.starts_with(&format!("my.toml:{}:", line_of_first("part = \"ADXL210\"")))
                && e.contains(
                    "channel 'ax' needs an accelerometer, but part AD780 is a temperature sensor"
                ),
            "{e}"
        );
        let e = broken("part = \"ENC03\"", "part = \"ADXL210\"");
        assert!(
            e.contains("channel 'wx' needs a gyro, but part ADXL210 is an accelerometer"),
            "{e}"
        );
        let e = broken("adc_full_scale_v = 5.0", "adc_full_scale_v = 0.0");
        assert!(
            e.starts_with(&format!(
                "my.toml:{}: [board] adc_full_scale_v must be",
                line_of_first("adc_full_scale_v")
            )),
            "{e}"
        );
        // Channels out of order.
        let e = broken("name = \"ay\"", "name = \"ax\"");
        assert!(e.contains("channel 'ax' where the record has 'ay'"), "{e}");
        // A flicker band the wrong way round, and a bias instability without its band.
        let e = broken(
            "bias_correlation_s = [1.0, 1000.0]",
            "bias_correlation_s = [1000.0, 1.0]",
        );
        assert!(
            e.starts_with("my.toml:") && e.contains("part ADXL210: bias_correlation_s must be"),
            "{e}"
        );
        let e = broken("bias_correlation_s = [1.0, 1000.0]", "");
        assert!(
            e.contains("bias_instability needs bias_correlation_s"),
            "{e}"
        );
    }

    #[test]
    fn a_digital_board_reads_its_words_in_offset_binary() {
        let (d, text) = BoardDescription::builtin("icm42688").unwrap();
        assert!(d.is_digital() && text.contains("digital_bits = 16"));
        let s = &d.spec;
        // Word 0 is mid-scale, +1 g is 2048 LSB above it, 1 °/s is 16.4 LSB.
        assert_eq!(s.si_to_ticks(Channel::Ax, 0.0), 32768);
        assert_eq!(
            s.si_to_ticks(Channel::Az, STANDARD_GRAVITY_M_S2),
            32768 + 2048
        );
        let one_deg_s = std::f64::consts::PI / 180.0;
        assert!((s.si_per_tick(Channel::Wz) - one_deg_s / 16.4).abs() < 1e-12);
        // ±2000 °/s (the word ends at 1998 °/s: 16.4 LSB is the rounded 32768/2000) and ±16 g
        // fit the 16-bit word; the temperature's zero word is 25 °C.
        assert!(s.si_to_ticks(Channel::Wx, -1990.0 * one_deg_s) > 0);
        assert!(s.si_to_ticks(Channel::Ay, 15.9 * STANDARD_GRAVITY_M_S2) < u16::MAX);
        assert!((s.ticks_to_si(Channel::Temp, 32768.0) - 25.0).abs() < 1e-12);
        let gyro = d.part_errors(Channel::Wx);
        assert!((gyro.full_scale_si.unwrap().to_degrees() - 2000.0).abs() < 1e-9);
        assert!(!BoardDescription::seed().is_digital());
        assert!(BoardDescription::builtin("nope").is_none());
    }

    #[test]
    fn a_digital_board_refuses_an_analog_chain_and_needs_its_lsb() {
        let (_, text) = BoardDescription::builtin("icm42688").unwrap();
        let err = |from: &str, to: &str| {
            assert!(text.contains(from), "{from}");
            format!(
                "{:#}",
                BoardDescription::parse(&text.replacen(from, to, 1), "imu.toml").unwrap_err()
            )
        };
        let e = err(
            "digital_bits = 16",
            "digital_bits = 16
adc_bits = 12",
        );
        assert!(e.contains("[board] adc_bits is an analog board's"), "{e}");
        let e = err("digital_bits = 16", "digital_bits = 24");
        assert!(
            e.contains("digital_bits = 24 is not an output word width"),
            "{e}"
        );
        let e = err("lsb_per_unit = 16.4", "gain = 2.0");
        assert!(
            e.starts_with("imu.toml:") && e.contains("channel 'wx': gain is an analog chain's"),
            "{e}"
        );
        let e = err("lsb_per_unit = 2048.0\n", "");
        assert!(
            e.contains("channel 'ay': a digital board's channel needs lsb_per_unit"),
            "{e}"
        );
        let e = err("digital_bits = 16", "");
        assert!(e.contains("[board] needs working_point_v"), "{e}");
        // The seed's analog board refuses a digital channel field.
        let e = broken("gain = 1.2", "lsb_per_unit = 1.2");
        assert!(e.contains("lsb_per_unit is a digital board's"), "{e}");
        // Ticks are 16 bit: a wider converter does not fit a record.
        let e = broken("adc_bits = 12", "adc_bits = 20");
        assert!(
            e.contains("adc_bits = 20 is not a converter resolution"),
            "{e}"
        );
    }

    #[test]
    fn the_env05_cubic_is_read_in_converter_ticks_of_the_unamplified_temp_pin() {
        let d = BoardDescription::seed();
        let c = d.part_errors(Channel::Wz).temp_cubic.unwrap();
        // 560 mV and 1.9 mV/°C at 1.2207 mV per tick.
        assert!((c.input_ticks_at_25c - 458.75).abs() < 0.01, "{c:?}");
        assert!((c.input_ticks_per_c - 1.5565).abs() < 1e-3, "{c:?}");
        assert!(d.part_errors(Channel::Wx).temp_cubic.is_none());
        let enc03 = d.part_errors(Channel::Wx);
        assert!((enc03.bias_instability_si.to_degrees() - 0.1).abs() < 1e-12);
        assert_eq!(enc03.bias_correlation_s, (1.0, 1000.0));
    }
}
