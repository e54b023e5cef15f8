//! `allan`: the noise of a static recording by the Allan variance — IEEE Std 952-1997
//! ("Specification format guide and test procedure for single-axis interferometric fiber
//! optic gyros", Annex C) and El-Sheimy, Hou & Niu 2008 ("Analysis and modeling of inertial
//! sensors using Allan variance", IEEE Trans. Instrum. Meas. 57(1)).
//!
//! Per motion channel (ax, ay, az, wx, wy, wz) of any source ([`crate::series::Series`]):
//! - [`deviation`]: the overlapping Allan variance at octave-spaced τ, one pass per τ;
//! - [`fit`]: the white noise N, bias instability B and rate random walk K fitted to it, and
//!   the board model's own figures for `--write-board`;
//! - [`model`]: the analytic curves of the simulator's noise model, to check against;
//! - [`units`]: datasheet units; [`checks`]: a recording too short, not static, with gaps;
//! - [`report`]: the table; [`board_file`]: the measured figures written into a board file;
//!   [`command`]: the subcommand. The log–log plot is in `viz::allan_plot`.

pub mod board_file;
pub mod checks;
pub mod command;
pub mod deviation;
pub mod fit;
pub mod model;
pub mod report;
pub mod units;

use crate::board::Channel;
use crate::series::{Series, channel_value};
use deviation::AllanPoint;
use fit::NoiseFit;
use model::PartModel;
use units::Sensor;

pub use crate::board::MOTION_CHANNELS;

/// How the curves are computed and fitted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AllanSettings {
    /// The longest τ leaves at least this many non-overlapping clusters (default 8: its
    /// estimate has about 12 degrees of freedom, ±20 % in deviation).
    pub min_clusters: usize,
    /// Where the fit starts on a channel whose anti-alias filter is known (a board's): this
    /// many periods of its cut-off (default 2: there the filter's loss of white noise,
    /// modelled in the fit, is known to 2·10⁻⁴; see [`model::filter_white_factor`]).
    pub fit_filter_periods: f64,
    /// Where it starts on a channel whose filter is not known (another IMU's log), s (default
    /// 0.2 s: ten periods of a 50 Hz filter, whose loss is then 1.7 %).
    pub fit_from_s: f64,
    /// And never below this many samples (default 8: at the shortest clusters the sampled
    /// filter's noise is not yet the continuous one the model describes).
    pub fit_min_samples: f64,
}

impl Default for AllanSettings {
    fn default() -> Self {
        Self {
            min_clusters: 8,
            fit_filter_periods: 2.0,
            fit_from_s: 0.2,
            fit_min_samples: 8.0,
        }
    }
}

impl AllanSettings {
    /// The shortest τ fitted on a channel with filter `cutoff_hz`, sampled every `tau0_s`.
    /// Fitting from 2/f_c rather than 0.2 s matters where the floor meets the white noise
    /// early: on the seed's ENV05 at 100 Hz, N came out 2–9 % low from 0.32 s (six seeds), and
    /// 0–2 % high from 0.08 s.
    pub fn fit_start_s(&self, cutoff_hz: Option<f64>, tau0_s: f64) -> f64 {
        let start = match cutoff_hz.filter(|f| *f > 0.0) {
            Some(fc) => self.fit_filter_periods / fc,
            None => self.fit_from_s,
        };
        start.max(self.fit_min_samples * tau0_s)
    }
}

/// The anti-alias filter of a channel where the source knows it (its board's).
pub fn cutoff_of(s: &Series, ch: Channel) -> Option<f64> {
    s.board
        .as_ref()
        .and_then(|b| b.description.spec.channel(ch).filter_cutoff_hz)
}

/// One channel's curve and fit, and for a source with a board the board model's.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelAllan {
    pub channel: Channel,
    pub sensor: Sensor,
    pub curve: Vec<AllanPoint>,
    pub fit: NoiseFit,
    /// The analytic curve of the board's configured noise (the simulator's model) at the same
    /// τ, and the same fit of it: what the board file says the table should read.
    pub model: Option<(Vec<AllanPoint>, NoiseFit)>,
}

/// The analysis of a whole recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Analysis {
    pub source: String,
    pub samples: usize,
    /// Sample interval, s.
    pub tau0_s: f64,
    pub settings: AllanSettings,
    pub channels: Vec<ChannelAllan>,
}

impl Analysis {
    pub fn channel(&self, ch: Channel) -> Option<&ChannelAllan> {
        self.channels.iter().find(|c| c.channel == ch)
    }
}

pub fn sensor_of(ch: Channel) -> Sensor {
    match ch {
        Channel::Wx | Channel::Wy | Channel::Wz => Sensor::Gyro,
        _ => Sensor::Accelerometer,
    }
}

/// The curves and fits of every motion channel of `s`, at cluster lengths `sizes` (see
/// [`checks::cluster_sizes`]), sampled every `tau0_s`. The channels run on their own threads
/// (each is one pass per τ over its samples). Fails only if no τ can be fitted.
pub fn analyse(
    s: &Series,
    tau0_s: f64,
    sizes: &[usize],
    settings: AllanSettings,
) -> anyhow::Result<Analysis> {
    let curves: Vec<Vec<AllanPoint>> = std::thread::scope(|scope| {
        let handles: Vec<_> = MOTION_CHANNELS
            .iter()
            .map(|&ch| {
                scope.spawn(move || {
                    let y: Vec<f64> = (0..s.len()).map(|i| channel_value(s, ch, i)).collect();
                    deviation::allan_curve(&y, tau0_s, sizes)
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_default())
            .collect()
    });
    let mut channels = Vec::with_capacity(MOTION_CHANNELS.len());
    for (&ch, curve) in MOTION_CHANNELS.iter().zip(curves) {
        let cutoff_hz = cutoff_of(s, ch);
        let from_s = settings.fit_start_s(cutoff_hz, tau0_s);
        let fit = fit::fit_datasheet(&curve, from_s, cutoff_hz).ok_or_else(|| {
            anyhow::anyhow!(
                "{}: channel {}: fewer than three τ from {} s to fit",
                s.source,
                ch.name(),
                units::plain(from_s)
            )
        })?;
        let model = s.board.as_ref().and_then(|b| {
            let part = PartModel::of(&b.description, ch, 1.0 / tau0_s);
            let model_curve: Vec<AllanPoint> = curve
                .iter()
                .map(|p| AllanPoint {
                    avar: part.avar(tau0_s, p.tau_s),
                    ..*p
                })
                .collect();
            fit::fit_datasheet(&model_curve, from_s, cutoff_hz).map(|f| (model_curve, f))
        });
        channels.push(ChannelAllan {
            channel: ch,
            sensor: sensor_of(ch),
            curve,
            fit,
            model,
        });
    }
    Ok(Analysis {
        source: s.source.clone(),
        samples: s.len(),
        tau0_s,
        settings,
        channels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::{LayoutArgs, SeriesArgs};

    fn simulated(duration_s: f64, rate_hz: f64, seed: u64) -> Series {
        let args = SeriesArgs {
            file: None,
            layout: LayoutArgs {
                preset: None,
                columns: None,
            },
            scenario: Some("still".into()),
            rate: rate_hz,
            duration: Some(duration_s),
            seed,
            board: None,
        };
        Series::load(&args).unwrap()
    }

    fn analysed(s: &Series) -> Analysis {
        let tau0 = 1.0 / s.rate_hz;
        let settings = AllanSettings::default();
        let sizes = checks::cluster_sizes(s, tau0, None, &settings).unwrap();
        analyse(s, tau0, &sizes, settings).unwrap()
    }

    /// The simulator's own board, on a static recording of 2000 s at 100 Hz (the seed's
    /// `still` in its fan duct): the fitted white noise of every channel within 10 % of the
    /// configured density — as the IEEE N, D/√2, folded by the anti-alias filter at 100 Hz,
    /// with the 12-bit converter's quantisation (white at the sample rate) added — and the
    /// measured deviation at τ = 1.28 s within 10 % of the analytic curve of the configured
    /// figures: past the 50/25 Hz filters (0.6 %/1.2 % of the white variance there), where the
    /// white noise and the wander both count. (Six seeds gave N 0.4–2.3 % high and the
    /// deviation at 1.28 s within ±4.4 %; at 5.12 s, ±9 %.)
    #[test]
    fn the_simulated_board_measures_its_configured_noise() {
        let s = simulated(2000.0, 100.0, 1);
        let a = analysed(&s);
        let board = &s.board.as_ref().unwrap().description;
        assert_eq!(a.channels.len(), 6);
        for c in &a.channels {
            let part = PartModel::of(board, c.channel, s.rate_hz);
            let expected_n =
                (part.alias * part.white_n.powi(2) + part.lsb.powi(2) / 12.0 * a.tau0_s).sqrt();
            let n_ratio = c.fit.white_n / expected_n;
            assert!(
                (n_ratio - 1.0).abs() < 0.10,
                "{}: fitted N {:.4e} vs configured {:.4e} (×{n_ratio:.3})",
                c.channel.name(),
                c.fit.white_n,
                expected_n
            );
            let p = c.curve.iter().find(|p| p.m == 128).unwrap();
            let model = part.avar(a.tau0_s, p.tau_s).sqrt();
            let ratio = p.adev() / model;
            assert!(
                (ratio - 1.0).abs() < 0.10,
                "{}: ADEV at {} s {:.4e} vs the model's {:.4e} (×{ratio:.3})",
                c.channel.name(),
                p.tau_s,
                p.adev(),
                model
            );
            // The board row is the same fit of the model's own curve.
            let (_, model_fit) = c.model.as_ref().unwrap();
            assert!((model_fit.white_n / expected_n - 1.0).abs() < 0.05);
        }
        // A board at rest in its duct is not flagged as moving.
        assert!(
            checks::static_warnings(&s, s.rate_hz).is_empty(),
            "{:?}",
            checks::static_warnings(&s, s.rate_hz)
        );
    }

    /// The overlapping deviation of a fixed file against allantools' `oadev` on the same
    /// text (tests/data/allan: the samples, allantools' figures, and the script that made
    /// both): agreement to 1e-9, cluster counts equal.
    #[test]
    fn agrees_with_allantools() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/allan");
        let samples: Vec<f64> = std::fs::read_to_string(dir.join("samples.txt"))
            .unwrap()
            .lines()
            .map(|l| l.trim().parse().unwrap())
            .collect();
        assert_eq!(samples.len(), 24_000);
        let reference = std::fs::read_to_string(dir.join("oadev_allantools.csv")).unwrap();
        let rows: Vec<(f64, f64, usize)> = reference
            .lines()
            .filter(|l| !l.starts_with('#') && !l.starts_with("tau"))
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                (
                    f[0].parse().unwrap(),
                    f[1].parse().unwrap(),
                    f[2].parse().unwrap(),
                )
            })
            .collect();
        let rate_hz = 100.0;
        let sizes = deviation::octave_sizes(samples.len(), 8, None);
        assert_eq!(sizes.len(), rows.len(), "the same octave τ");
        let curve = deviation::allan_curve(&samples, 1.0 / rate_hz, &sizes);
        let phase = deviation::phase(&samples);
        for (p, &(tau, adev, n)) in curve.iter().zip(&rows) {
            assert!((p.tau_s - tau).abs() < 1e-12, "τ {} vs {tau}", p.tau_s);
            assert_eq!(phase.len() - 2 * p.m, n, "clusters at τ {tau}");
            let rel = (p.adev() / adev - 1.0).abs();
            assert!(
                rel < 1e-9,
                "τ {tau}: {} vs allantools {adev} ({rel:.1e})",
                p.adev()
            );
        }
    }

    #[test]
    fn a_recording_too_short_for_the_tau_asked_is_refused() {
        let s = simulated(30.0, 100.0, 1);
        let settings = AllanSettings::default();
        let e = checks::cluster_sizes(&s, 0.01, Some(100.0), &settings)
            .unwrap_err()
            .to_string();
        assert!(e.contains("--max-tau 100 s needs at least 800 s"), "{e}");
        assert!(e.contains("enough for τ up to 3.75 s"), "{e}");
        assert!(e.contains("30.0 s"), "{e}");
        // The fit starts at 2/f_c: 0.08 s on the 25 Hz ENV05 at 100 Hz (an octave τ: 0.08 s).
        // 30 s leave τ up to 3.75 s: three octaves from 0.08 s need 0.32 s, fine …
        assert!(checks::cluster_sizes(&s, 0.01, None, &settings).is_ok());
        // … 2 s do not.
        let short = simulated(2.0, 100.0, 1);
        let e = checks::cluster_sizes(&short, 0.01, None, &settings)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("fewer than three octaves of τ from 0.08 s"),
            "{e}"
        );
        assert!(e.contains("at least 2.56 s of data"), "{e}");
    }

    #[test]
    fn a_board_that_moves_is_warned_about() {
        let mut s = simulated(60.0, 100.0, 2);
        // Turned by 90° about z between 30 s and 32 s: 45 °/s on wz, gravity unchanged.
        for i in 3000..3200 {
            s.gyro_rad_s[i].z += 45f64.to_radians();
        }
        let w = checks::static_warnings(&s, s.rate_hz);
        assert!(w.iter().any(|w| w.contains("the board moved")), "{w:?}");
        assert!(w.iter().any(|w| w.contains("t ≈ 30.0 s")), "{w:?}");
        // Tilted by 10° for the second half: the halves' specific force differ.
        let mut s = simulated(60.0, 100.0, 2);
        let tilt = nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::x_axis(), 0.17);
        for a in &mut s.accel_m_s2[3000..] {
            *a = tilt * *a;
        }
        let w = checks::static_warnings(&s, s.rate_hz);
        assert!(
            w.iter()
                .any(|w| w.contains("differs between the halves by 9.")),
            "{w:?}"
        );
        // NaN samples are refused before any of this, with the channel named.
        s.gyro_rad_s[10].y = f64::NAN;
        let e = s.require_finite().unwrap_err().to_string();
        assert!(
            e.contains("sample 11") && e.contains("non-finite wy"),
            "{e}"
        );
    }

    /// `--write-board`: the copy reads back as a board, with every changed figure marked and
    /// the rest of the file as it was; the figures it writes are the simulator's own within
    /// 10 % (noise density) and 25 % (the wander's σ, from 2000 s against its 1000 s band).
    #[test]
    fn the_written_board_carries_the_measured_figures() {
        let s = simulated(2000.0, 100.0, 1);
        let a = analysed(&s);
        let board = s.board.as_ref().unwrap();
        let parts = board_file::measured_parts(&a, &board.description, &board.toml, true).unwrap();
        assert_eq!(
            parts.iter().map(|p| p.part.as_str()).collect::<Vec<_>>(),
            ["ADXL210", "ENC03", "ENV05"]
        );
        let text = board_file::rewrite(&board.toml, &parts, "still-2000", &s.source).unwrap();
        let written = board_file::verify(&text, "measured.toml", &parts).unwrap();
        for p in &parts {
            let configured = &board.description.parts[&p.part];
            let per_unit = p.kind.si_per_unit();
            let d = p.noise_density * per_unit / configured.noise_density_si_per_sqrt_hz;
            assert!((d - 1.0).abs() < 0.10, "{}: noise density ×{d:.3}", p.part);
            let b = p.bias_instability * per_unit / configured.bias_instability_si;
            assert!((b - 1.0).abs() < 0.25, "{}: wander σ ×{b:.3}", p.part);
            assert_eq!(written.parts[&p.part].bias_correlation_s, (1.0, 1000.0));
        }
        // Three marked lines per part; every other line of the original kept, in order.
        let marked = text
            .lines()
            .filter(|l| l.contains("measured by `allan` from still-2000"));
        assert_eq!(marked.count(), 9);
        // The header comment ends at the first blank line; the original follows.
        let (header, body) = text.split_once("\n\n").unwrap();
        assert!(header.lines().all(|l| l.starts_with('#')));
        let kept: Vec<&str> = body
            .lines()
            .filter(|l| !l.contains("measured by `allan`"))
            .collect();
        let original: Vec<&str> = board
            .toml
            .lines()
            .filter(|l| {
                let t = l.trim_start();
                let motion_key = ["noise_density", "bias_instability ", "rate_random_walk"]
                    .iter()
                    .any(|k| t.starts_with(k));
                !motion_key || l.contains("°C/√Hz") // the temperature part is left alone
            })
            .collect();
        assert_eq!(kept, original);
        assert!(text.starts_with("# Noise figures of ADXL210, ENC03, ENV05 measured by"));
    }
}
