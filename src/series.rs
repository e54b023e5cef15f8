//! A recording loaded whole into memory, in SI units, for the offline analyses that need every
//! sample at once (`allan`, `calibrate`): from any source the navigation reads — the
//! simulator (`--scenario`), a raw recording, or another IMU's log (`--preset`/`--columns`).
//!
//! Ticks are converted with the board's nominal chain only (working point, sensitivity, gain:
//! [`crate::board::BoardSpec::ticks_to_si`]): no Null, no temperature compensation, no
//! calibration — those are what the analyses find. Commands, GPS epochs and notes are left
//! out; the source's notes reach the terminal (the first ten, then their count).

use crate::app::Board;
use crate::board::{CHANNEL_COUNT, Channel};
use crate::cli::SeriesArgs;
use crate::recording::{BoardRef, ReplaySource};
use crate::sample::{Reading, SourceItem};
use crate::source::Source;
use anyhow::{Result, bail};
use nalgebra::Vector3;

/// Notes of the source printed in full; the rest are counted.
const MAX_NOTES_SHOWN: usize = 10;

/// The samples of one recording, channel by channel.
pub struct Series {
    /// What the samples came from, in one line (the source's own description).
    pub source: String,
    /// Nominal sample rate, Hz.
    pub rate_hz: f64,
    pub t_s: Vec<f64>,
    /// Specific force along the body axes (x right, y forward, z up), m/s², nominal scale.
    pub accel_m_s2: Vec<Vector3<f64>>,
    pub gyro_rad_s: Vec<Vector3<f64>>,
    /// Board temperature, °C; NaN for a source without a temperature channel.
    pub temp_c: Vec<f64>,
    /// The board the ticks were read with (None for an SI source), and the hash of the board
    /// text the recording names (a raw recording's header; the simulator's own board).
    pub board: Option<Board>,
    pub recorded_board: Option<BoardRef>,
    /// The simulator's seed (the board unit), for a simulated series.
    pub sim_seed: Option<u64>,
    /// The simulator's true sensor biases at each sample, when asked for
    /// ([`Series::read_with_truth`]; empty otherwise).
    pub true_bias: Vec<crate::sample::SensorBias>,
    /// Records lost between samples (sequence gaps), and the first one's time.
    pub missing_records: u64,
    pub first_gap_t_s: Option<f64>,
}

/// One channel of a series by the record order's index (ax, ay, az, wx, wy, wz, T).
pub fn channel_value(s: &Series, ch: Channel, i: usize) -> f64 {
    match ch {
        Channel::Ax => s.accel_m_s2[i].x,
        Channel::Ay => s.accel_m_s2[i].y,
        Channel::Az => s.accel_m_s2[i].z,
        Channel::Wx => s.gyro_rad_s[i].x,
        Channel::Wy => s.gyro_rad_s[i].y,
        Channel::Wz => s.gyro_rad_s[i].z,
        Channel::Temp => s.temp_c[i],
    }
}

impl Series {
    /// A series of motion samples held in memory, at a fixed rate from t = 0 (no board, no
    /// temperature): what a benchmark or a test analyses.
    pub fn from_motion(
        source: &str,
        rate_hz: f64,
        accel_m_s2: Vec<Vector3<f64>>,
        gyro_rad_s: Vec<Vector3<f64>>,
    ) -> Self {
        let n = accel_m_s2.len();
        Self {
            source: source.to_string(),
            rate_hz,
            t_s: (0..n).map(|i| i as f64 / rate_hz).collect(),
            accel_m_s2,
            gyro_rad_s,
            temp_c: vec![f64::NAN; n],
            board: None,
            recorded_board: None,
            sim_seed: None,
            true_bias: Vec::new(),
            missing_records: 0,
            first_gap_t_s: None,
        }
    }

    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// Whether the source has a temperature channel.
    pub fn has_temperature(&self) -> bool {
        self.temp_c.iter().any(|t| t.is_finite())
    }

    /// The first sample with a non-finite motion value: (index, time, channel name).
    pub fn first_non_finite(&self) -> Option<(usize, f64, &'static str)> {
        (0..self.len()).find_map(|i| {
            crate::board::MOTION_CHANNELS
                .iter()
                .find(|&&ch| !channel_value(self, ch, i).is_finite())
                .map(|ch| (i, self.t_s[i], ch.name()))
        })
    }

    /// Refuse a series with a non-finite motion value, naming the first (an analysis over
    /// windows would otherwise carry it into every mean).
    pub fn require_finite(&self) -> Result<()> {
        if let Some((i, t, name)) = self.first_non_finite() {
            bail!(
                "{}: sample {} (t = {t:.3} s) has a non-finite {name}; the analysis needs \
                 finite values throughout (cut the log, or fix the source)",
                self.source,
                i + 1
            );
        }
        Ok(())
    }

    /// Read every sample of a source. `board` converts ticks (None: an SI source).
    pub fn read(source: &mut dyn Source, board: Option<Board>) -> Result<Self> {
        Self::read_keeping(source, board, false)
    }

    /// Read a simulation, keeping its true sensor biases (for checks of a fit).
    pub fn read_with_truth(source: &mut dyn Source, board: Option<Board>) -> Result<Self> {
        Self::read_keeping(source, board, true)
    }

    fn read_keeping(source: &mut dyn Source, board: Option<Board>, truth: bool) -> Result<Self> {
        let capacity = source
            .expected_samples()
            .map_or(0, |n| n.min(50_000_000) as usize);
        let mut s = Self {
            source: source.describe(),
            rate_hz: source.rate_hz(),
            t_s: Vec::with_capacity(capacity),
            accel_m_s2: Vec::with_capacity(capacity),
            gyro_rad_s: Vec::with_capacity(capacity),
            temp_c: Vec::with_capacity(capacity),
            recorded_board: board
                .as_ref()
                .map(|b| BoardRef::from_toml(&b.description.name, &b.toml)),
            board,
            sim_seed: None,
            true_bias: Vec::new(),
            missing_records: 0,
            first_gap_t_s: None,
        };
        let mut last_seq: Option<u64> = None;
        let mut notes = 0usize;
        while let Some(item) = source.next_item()? {
            if let SourceItem::Note { t_s, level, text } = &item {
                // What the source says (a skipped line, a gap) reaches the terminal: the
                // first few in full, then their count.
                notes += 1;
                if notes <= MAX_NOTES_SHOWN {
                    eprintln!("lowcost-ins: {}{text} (at {t_s:.3} s)", level.prefix());
                }
                continue;
            }
            let SourceItem::Sample { reading, truth: t } = item else {
                continue;
            };
            if truth && let Some(b) = t.and_then(|t| t.sensor_bias) {
                s.true_bias.push(b);
            }
            if let Some(prev) = last_seq
                && reading.seq() > prev + 1
            {
                s.missing_records += reading.seq() - prev - 1;
                s.first_gap_t_s.get_or_insert(reading.t_s());
            }
            last_seq = Some(reading.seq());
            s.push(&reading)?;
        }
        if notes > MAX_NOTES_SHOWN {
            eprintln!(
                "lowcost-ins: … {} more notes from the source",
                notes - MAX_NOTES_SHOWN
            );
        }
        Ok(s)
    }

    fn push(&mut self, reading: &Reading) -> Result<()> {
        match reading {
            Reading::Ticks(raw) => {
                let Some(board) = &self.board else {
                    bail!(
                        "{}: the source delivers DAQ ticks but no board was given to read them",
                        self.source
                    );
                };
                let spec = &board.description.spec;
                let si: [f64; CHANNEL_COUNT] = crate::board::CHANNELS
                    .map(|ch| spec.ticks_to_si(ch, f64::from(raw.ticks[ch.index()])));
                self.t_s.push(raw.t_s);
                self.accel_m_s2.push(Vector3::new(si[0], si[1], si[2]));
                self.gyro_rad_s.push(Vector3::new(si[3], si[4], si[5]));
                self.temp_c.push(si[Channel::Temp.index()]);
            }
            Reading::Si(x) => {
                self.t_s.push(x.t_s);
                self.accel_m_s2.push(x.accel_body_m_s2);
                self.gyro_rad_s.push(x.gyro_body_rad_s);
                self.temp_c.push(x.temp_c.unwrap_or(f64::NAN));
            }
        }
        Ok(())
    }

    /// Load what the arguments name: a raw recording or an imported log (FILE), else the
    /// simulator (`--scenario`).
    pub fn load(args: &SeriesArgs) -> Result<Self> {
        Self::load_keeping(args, false)
    }

    /// The same, keeping a simulation's true sensor biases (for the fits' comparison with
    /// the truth).
    pub fn load_with_truth(args: &SeriesArgs) -> Result<Self> {
        Self::load_keeping(args, true)
    }

    fn load_keeping(args: &SeriesArgs, truth: bool) -> Result<Self> {
        match (&args.file, &args.scenario) {
            (Some(path), _) => Self::load_file(path, args),
            (None, Some(scenario)) => Self::simulate(args, scenario, truth),
            // The command line asks for one (`SeriesArgs`'s group); arguments built in code
            // may still name neither.
            (None, None) => bail!(
                "say what to analyse: a raw recording or another IMU's log (FILE, with \
                 --preset/--columns for a log), or the simulator (--scenario NAME)"
            ),
        }
    }

    fn load_file(path: &std::path::Path, args: &SeriesArgs) -> Result<Self> {
        if !path.exists() {
            bail!("{}: no such file or directory", path.display());
        }
        if crate::recording::looks_like_recording(path) {
            let mut source = ReplaySource::open(path)?;
            let recorded = source.header().board.clone();
            let board = crate::commands::recording_board(&source, args.board.as_deref(), path)?;
            let mut s = Self::read(&mut source, Some(board))?;
            if let Some(r) = recorded {
                s.recorded_board = Some(r);
            }
            s.sim_seed = sim_seed_of(&s.source);
            return Ok(s);
        }
        if args.board.is_some() {
            bail!(
                "{} is another IMU's log in SI units: --board reads a raw recording's ticks and \
                 does not apply",
                path.display()
            );
        }
        let spec = crate::commands::import_spec(&args.layout, Some(path))?;
        let mut source = crate::source::import::ImportSource::open(path, &spec)?;
        Self::read(&mut source, None)
    }

    fn simulate(args: &SeriesArgs, scenario: &str, truth: bool) -> Result<Self> {
        let sim = crate::cli::SimArgs {
            scenario: scenario.to_string(),
            rate: args.rate,
            duration: args.duration,
            board: args.board.clone(),
            seed: args.seed,
            earth_rotation: crate::cli::OnOff::On,
        };
        let board = crate::app::sim_board(&sim)?;
        let mut source = crate::app::sim_source(&sim, false, board.description.clone())?;
        let mut s = Self::read_keeping(&mut source, Some(board), truth)?;
        s.sim_seed = Some(args.seed);
        Ok(s)
    }
}

/// The seed named in a simulated source's description ("…, seed 7"), for a recording of the
/// simulator: the board unit a calibration belongs to.
pub fn sim_seed_of(description: &str) -> Option<u64> {
    if !description.contains("simulated sensor board") {
        return None;
    }
    let at = description.rfind("seed ")?;
    let digits: String = description[at + 5..]
        .chars()
        .take_while(char::is_ascii_digit)
        .collect();
    digits.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_recording_of_the_simulator_names_its_seed() {
        assert_eq!(
            sim_seed_of(
                "replay of x.lcr (binary, 150 Hz, ticks): simulated sensor board 'seed', scenario 'still', 150 Hz, 120.0 s, seed 17"
            ),
            Some(17)
        );
        assert_eq!(sim_seed_of("x-io log, seed 3"), None);
    }

    #[test]
    fn the_simulator_is_read_in_nominal_si() {
        let args = SeriesArgs {
            file: None,
            layout: crate::cli::LayoutArgs {
                preset: None,
                columns: None,
            },
            scenario: Some("still".into()),
            rate: 100.0,
            duration: Some(5.0),
            seed: 3,
            board: None,
        };
        let s = Series::load(&args).unwrap();
        assert_eq!(s.len(), 500);
        assert_eq!(s.sim_seed, Some(3));
        // At rest, level: about +1 g on z (zero offsets up to 0.1 g), little on the gyros.
        let az = s.accel_m_s2.iter().map(|a| a.z).sum::<f64>() / 500.0;
        assert!((az - 9.81).abs() < 1.5, "{az}");
        assert!(s.has_temperature());
        s.require_finite().unwrap();
    }
}
