//! Navigation, layered as the DESIGN's rules of thumb say: a front end that runs once per
//! record (sensor model, Null, rail watch; `front_end`), then the modes side by side on the
//! same corrected record, each with its own commands, diagnostics and solution:
//! - `levelling` — the seed's Espresso chain of 2000 (§5.3.2, §6): strapdown with the
//!   constant-rate gravity levelling while Feedback is on, the free inertial solution while it
//!   is off (`seed_mode`);
//! - `filter` — the error-state Kalman filter with gravity, magnetometer and rest aiding
//!   (`filter`), the thesis' outlook (§7.2.4, §8–9).
//!
//! The navigation owns the world frame: GPS fixes come as latitude, longitude and height, and
//! its [`frame::LocalFrame`] places them all in one ENU world about an origin it chose (the
//! first fix), for the filter, the viewer and the export alike.
//!
//! Commands (Null, Initialize, Feedback) arrive between records. Before the first Initialize
//! only the levelling's attitude runs (the Cockpit is alive from switch-on); the filter
//! starts at Initialize.

pub mod earth;
pub mod filter;
pub mod frame;
pub mod front_end;
pub mod gps;
pub mod latency;
pub mod levelling;
pub mod nulling;
pub mod seed_mode;
pub mod sensor_model;
pub mod solution;
pub mod stillness;
pub mod strapdown;

use crate::board::channel::Channel;
use crate::sample::{Command, Reading, SiSample, SourceItem};
use filter::{Filter, FilterDiagnostics, FilterEvent, FilterSettings};
use front_end::FrontEnd;
use levelling::LevellingSettings;
use seed_mode::{LevellingMode, LevellingState};
use sensor_model::NullOffsets;
use solution::Solution;

/// Which attitude mechanisation the levelling mode runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mechanisation {
    /// Unit quaternion with the two-sample coning algorithm (no singularity).
    Quaternion,
    /// The seed's Euler-angle rates, summed (singular at ±90° pitch).
    Euler,
}

/// A navigation mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ModeId {
    Levelling,
    Filter,
}

impl ModeId {
    pub const ALL: [ModeId; 2] = [ModeId::Levelling, ModeId::Filter];

    /// Name in entity paths, the export and messages.
    pub fn name(self) -> &'static str {
        match self {
            ModeId::Levelling => "levelling",
            ModeId::Filter => "filter",
        }
    }
}

/// Settings of the navigation, with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavSettings {
    pub mechanisation: Mechanisation,
    pub levelling: LevellingSettings,
    /// Levelling state at start (the scenario or a key switches it later).
    pub feedback_at_start: bool,
    /// A Null assumes the board level (the seed's procedure, for its board); else only still.
    pub level_null: bool,
    /// The filter mode, if it runs.
    pub filter: Option<FilterSettings>,
    /// The mode the Cockpit follows (the levelling while the chosen one has not started).
    pub cockpit: ModeId,
}

impl NavSettings {
    /// The modes these settings run, in order.
    pub fn modes(&self) -> Vec<ModeId> {
        let mut m = vec![ModeId::Levelling];
        if self.filter.is_some() {
            m.push(ModeId::Filter);
        }
        m
    }
}

impl Default for NavSettings {
    fn default() -> Self {
        Self {
            mechanisation: Mechanisation::Quaternion,
            levelling: LevellingSettings::default(),
            feedback_at_start: false,
            level_null: true,
            filter: None,
            cockpit: ModeId::Levelling,
        }
    }
}

/// Something the navigation did that belongs in the event log.
#[derive(Debug, Clone, PartialEq)]
pub enum NavEvent {
    NullStarted,
    /// Nulling ended and its offsets were adopted.
    NullFinished {
        samples: u64,
        offsets: NullOffsets,
    },
    /// Nulling was stopped before a single record was averaged.
    NullEmpty,
    /// The board moved while nulling (its rates spread beyond their noise): no offsets were
    /// taken.
    NullMoved {
        samples: u64,
        stillness: stillness::Stillness,
    },
    Initialized {
        temp_ref_c: Option<f64>,
    },
    Feedback(bool),
    /// The Euler mechanisation met its singularity (pitch ±90°) and held its last angles.
    EulerSingular {
        pitch_deg: f64,
    },
    /// A channel read the converter's rail (0 or full scale) for the first time: its values
    /// are clipped from here on (a gain too high, or a motion beyond the range).
    AtRail {
        channel: Channel,
        ticks: u16,
    },
    Filter(FilterEvent),
}

/// The filter mode's part of a record's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterState {
    pub solution: Solution,
    pub diagnostics: FilterDiagnostics,
    pub initialized: bool,
}

/// The navigation after one record: the corrected record and every mode's solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavState {
    /// The record as the navigation used it: in SI, temperature-compensated and nulled.
    pub imu: SiSample,
    pub nulling: bool,
    pub initialized: bool,
    pub levelling: LevellingState,
    pub filter: Option<FilterState>,
    pub cockpit: ModeId,
    /// Where the world's origin is on the Earth, once a fix has placed it.
    pub origin: Option<crate::geodesy::Geodetic>,
}

impl NavState {
    /// A mode's solution, if it runs (and, for the filter, has started).
    pub fn solution(&self, mode: ModeId) -> Option<&Solution> {
        match mode {
            ModeId::Levelling => Some(&self.levelling.solution),
            ModeId::Filter => self
                .filter
                .as_ref()
                .filter(|f| f.initialized)
                .map(|f| &f.solution),
        }
    }

    /// The solution the Cockpit shows.
    pub fn cockpit_solution(&self) -> &Solution {
        self.solution(self.cockpit)
            .unwrap_or(&self.levelling.solution)
    }
}

/// What [`Navigator::feed`] made of an item.
#[derive(Debug, Clone, PartialEq)]
pub enum Fed<'a> {
    /// A command was applied.
    Command(Command),
    /// A sample was navigated: the navigator's state after it (a copy where it is kept).
    State(&'a NavState),
    /// Passed on to the caller (a GPS epoch, after the filter used it; a source's note).
    Passed,
}

/// The navigation orchestrator: the front end, then every mode that runs.
pub struct Navigator {
    front: FrontEnd,
    levelling: LevellingMode,
    filter: Option<Filter>,
    filter_events: Vec<FilterEvent>,
    frame: frame::LocalFrame,
    /// The state after the latest record, updated in place by `process` (it also holds which
    /// mode the Cockpit follows and whether Initialize was given).
    state: NavState,
}

impl Navigator {
    pub fn new(board: crate::board::BoardSpec, settings: NavSettings) -> Self {
        let mut nav = Self {
            front: FrontEnd::new(board, settings.level_null),
            levelling: LevellingMode::new(
                settings.mechanisation,
                settings.levelling,
                settings.feedback_at_start,
            ),
            filter: settings.filter.map(|f| {
                Filter::new(FilterSettings {
                    level_null: settings.level_null,
                    ..f
                })
            }),
            filter_events: Vec::new(),
            frame: frame::LocalFrame::default(),
            state: NavState {
                imu: SiSample {
                    seq: 0,
                    t_s: 0.0,
                    accel_body_m_s2: nalgebra::Vector3::zeros(),
                    gyro_body_rad_s: nalgebra::Vector3::zeros(),
                    mag_body_ut: None,
                    temp_c: None,
                },
                nulling: false,
                initialized: false,
                levelling: LevellingState::default(),
                filter: None,
                cockpit: settings.cockpit,
                origin: None,
            },
        };
        // Each record's parts are overwritten by `process` and only read after it: the
        // filter's part exists from the start so `process` can write it in place.
        nav.state.filter = nav.filter.as_ref().map(|f| FilterState {
            solution: f.solution(),
            diagnostics: *f.diagnostics(),
            initialized: f.is_initialized(),
        });
        nav
    }

    /// The world frame every position is in.
    pub fn frame(&self) -> &frame::LocalFrame {
        &self.frame
    }

    pub fn filter(&self) -> Option<&Filter> {
        self.filter.as_ref()
    }

    /// Apply a Cockpit command; returns what happened, for the event log.
    pub fn command(&mut self, command: Command) -> Vec<NavEvent> {
        match command {
            Command::NullStart => {
                if let Some(f) = self.filter.as_mut() {
                    f.rest_window_start();
                }
                vec![self.front.null_start()]
            }
            Command::NullStop => {
                let event = self.front.null_stop();
                if let Some(f) = self.filter.as_mut() {
                    match &event {
                        NavEvent::NullFinished { .. } => {
                            f.null_ended();
                            f.null_taken();
                        }
                        NavEvent::NullMoved { .. } => f.null_ended(),
                        _ => {}
                    }
                }
                vec![event]
            }
            Command::NullToggle => self.command(if self.front.null_toggle_is_stop() {
                Command::NullStop
            } else {
                Command::NullStart
            }),
            Command::Initialize => {
                self.levelling.initialize();
                self.state.initialized = true;
                let mut events = vec![NavEvent::Initialized {
                    temp_ref_c: self.front.temp_ref_c(),
                }];
                if let Some(f) = self.filter.as_mut() {
                    let mut fe = Vec::new();
                    f.initialize(self.front.null_means(), &mut fe);
                    events.extend(fe.into_iter().map(NavEvent::Filter));
                }
                events
            }
            Command::Feedback(on) => {
                self.levelling.set_feedback(on);
                vec![NavEvent::Feedback(on)]
            }
            Command::FeedbackToggle => {
                self.command(Command::Feedback(!self.levelling.feedback_on()))
            }
        }
    }

    /// The one loop body every consumer of a source shares (the pipeline, `drift`, `bench`,
    /// `accuracy`): a command is applied, a sample navigated, anything else handed back.
    /// Events go to `events`.
    pub fn feed(&mut self, item: &SourceItem, events: &mut Vec<NavEvent>) -> Fed<'_> {
        match item {
            SourceItem::Command { command, .. } => {
                events.extend(self.command(*command));
                Fed::Command(*command)
            }
            SourceItem::Sample { reading, .. } => Fed::State(self.process(reading, events)),
            SourceItem::Gps(fix) => {
                self.gps(fix, events);
                Fed::Passed
            }
            SourceItem::Note { .. } => Fed::Passed,
        }
    }

    /// A GPS epoch: placed in the world (the first fix chooses its origin), then used by the
    /// filter (the levelling has no use for one). Returns where it was placed.
    pub fn gps(
        &mut self,
        fix: &crate::sample::GpsFix,
        events: &mut Vec<NavEvent>,
    ) -> Option<nalgebra::Vector3<f64>> {
        let position_world_m = self.frame.place(fix);
        if let Some(f) = self.filter.as_mut() {
            // The origin's latitude places the Earth's rotation (`earth`) where nobody did.
            if let Some(origin) = self.frame.origin() {
                f.learn_latitude(origin.lat_deg, &mut self.filter_events);
            }
            // The records show the motion of `latency_s` before their time: the fix's moment
            // is that much later on their clock (a copy only where there is a delay).
            let latency_s = self.front.latency_s();
            let shifted;
            let fix = if latency_s > 0.0 {
                shifted = crate::sample::GpsFix {
                    t_s: fix.t_s + latency_s,
                    ..fix.clone()
                };
                &shifted
            } else {
                fix
            };
            f.gps(fix, position_world_m, &mut self.filter_events);
            events.extend(self.filter_events.drain(..).map(NavEvent::Filter));
        }
        position_world_m
    }

    /// Process one record; events (an Euler singularity, a rail) are appended to `events`.
    pub fn process(&mut self, reading: &Reading, events: &mut Vec<NavEvent>) -> &NavState {
        let imu = self.front.process(reading, events);
        // Every mode navigates the record as the moment it describes; what it shows is moved
        // forward to the record's time (`latency`).
        let latency_s = self.front.latency_s();
        // The state (1.8 kB with the filter's aid records) is updated where it lives, each
        // mode writing its own part: built and returned by value it was copied four times a
        // record, a tenth of the navigation's time (`bench`).
        let state = &mut self.state;
        state.imu = imu;
        state.nulling = self.front.nulling();
        state.origin = self.frame.origin();
        self.levelling
            .process(&imu, latency_s, events, &mut state.levelling);
        if let (Some(f), Some(shown)) = (self.filter.as_mut(), state.filter.as_mut()) {
            f.process(&imu, &mut self.filter_events);
            f.show(latency_s, shown);
        }
        events.extend(self.filter_events.drain(..).map(NavEvent::Filter));
        &self.state
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::board::{BoardSpec, CHANNEL_COUNT};
    use crate::consts::STANDARD_GRAVITY_M_S2;

    #[test]
    fn a_channel_at_a_rail_is_reported_once() {
        let board = BoardSpec::seed_board();
        let mut nav = Navigator::new(board.clone(), NavSettings::default());
        let mut events = Vec::new();
        let mut ticks = [2048u16; CHANNEL_COUNT];
        let mut read = |seq: u64, ticks, events: &mut Vec<NavEvent>| {
            let reading = Reading::Ticks(crate::sample::RawSample {
                seq,
                t_s: seq as f64 / 300.0,
                ticks,
            });
            nav.process(&reading, events);
        };
        read(0, ticks, &mut events);
        assert!(events.is_empty());
        ticks[2] = board.adc.max_ticks();
        ticks[4] = 0;
        for seq in 1..10 {
            read(seq, ticks, &mut events);
        }
        assert_eq!(
            events,
            [
                NavEvent::AtRail {
                    channel: Channel::Az,
                    ticks: 4095
                },
                NavEvent::AtRail {
                    channel: Channel::Wy,
                    ticks: 0
                }
            ]
        );
    }

    #[test]
    fn null_then_initialize_gives_a_level_board_at_the_origin() {
        let board = BoardSpec::seed_board();
        let mut nav = Navigator::new(board.clone(), NavSettings::default());
        let mut events = Vec::new();
        // A still board whose gyros sit 7 ticks high.
        let mut ticks = [2055u16, 2055, 2048, 2055, 2055, 2055, 2048];
        ticks[2] = board.si_to_ticks(crate::board::Channel::Az, STANDARD_GRAVITY_M_S2) + 7;
        let raw = |seq: u64| {
            Reading::Ticks(crate::sample::RawSample {
                seq,
                t_s: seq as f64 / 300.0,
                ticks,
            })
        };
        assert_eq!(nav.command(Command::NullStart), vec![NavEvent::NullStarted]);
        for k in 0..300 {
            nav.process(&raw(k), &mut events);
        }
        assert!(matches!(
            nav.command(Command::NullStop)[0],
            NavEvent::NullFinished { samples: 300, .. }
        ));
        nav.command(Command::Initialize);
        let mut last = None;
        for k in 300..3300 {
            last = Some(nav.process(&raw(k), &mut events));
        }
        let s = last.unwrap();
        assert!(s.levelling.solution.world_from_body.angle() < 1e-12);
        assert!(s.levelling.solution.position_world_m.norm() < 1e-9);
        assert!(events.is_empty());
    }

    /// A 9-axis log whose Null ran on a turntable (30 °/s about the vertical, level, at its
    /// centre): a constant rate and no centripetal force, which only the field's sweep tells
    /// from an offset — no offsets, and the filter starts in motion.
    #[test]
    fn a_null_on_a_turntable_is_told_by_the_magnetometer() {
        use nalgebra::{Rotation3, Vector3};
        let settings = NavSettings {
            level_null: false,
            filter: Some(filter::FilterSettings::for_unknown_imu()),
            ..NavSettings::default()
        };
        let mut nav = Navigator::new(BoardSpec::seed_board(), settings);
        let mut events = Vec::new();
        let yaw_rate = 30f64.to_radians();
        nav.command(Command::NullStart);
        for k in 0..300u64 {
            let t = k as f64 / 300.0;
            let wobble = 1e-4 * (((k * 7919) % 13) as f64 - 6.0);
            let field = Rotation3::from_axis_angle(&Vector3::z_axis(), -yaw_rate * t)
                * Vector3::new(0.0, 21.0, -44.0);
            let reading = Reading::Si(SiSample {
                seq: k,
                t_s: t,
                accel_body_m_s2: Vector3::new(0.0, 0.0, STANDARD_GRAVITY_M_S2),
                gyro_body_rad_s: Vector3::new(wobble, -wobble, yaw_rate + wobble),
                mag_body_ut: Some(field + Vector3::repeat(wobble * 1e3)),
                temp_c: None,
            });
            nav.process(&reading, &mut events);
        }
        let null = nav.command(Command::NullStop);
        assert!(
            matches!(
                null[0],
                NavEvent::NullMoved {
                    stillness: stillness::Stillness::Turned { .. },
                    ..
                }
            ),
            "{null:?}"
        );
        assert!(nav.front.null_means().is_none());
        let started = nav.command(Command::Initialize);
        assert!(
            started.iter().any(|e| matches!(
                e,
                NavEvent::Filter(FilterEvent::Started {
                    in_motion: Some(_),
                    ..
                })
            )),
            "{started:?}"
        );
    }

    /// A log whose Null falls on a hand swinging the board (40 °/s at 1.5 Hz about x, on a
    /// gyro whose offset is 2 °/s): the Null says the board moved and takes no offsets — a
    /// mean over a swing is the swing's, not the gyro's zero — and the filter starts in
    /// motion, its gyro offsets left to learn from the turn-on bias's σ. The same log held
    /// still gives the offsets.
    #[test]
    fn a_null_over_a_moving_board_takes_no_offsets_and_the_filter_starts_in_motion() {
        use nalgebra::Vector3;
        let offset = Vector3::new(2f64.to_radians(), 0.0, 0.0);
        let settings = NavSettings {
            level_null: false,
            filter: Some(filter::FilterSettings::for_unknown_imu()),
            ..NavSettings::default()
        };
        // Swinging through the Null; still; still, with a second between the Null's end and
        // Initialize (the Cockpit's keys: the records after the Null have its offsets taken
        // off, and a window that went on through them read the offsets' step as a motion);
        // the same, the board banked by 10° in that second (the gyros carry the Null's means
        // through the turn).
        for (swinging, wait, bank_after_deg_s) in [
            (true, false, 0.0f64),
            (false, false, 0.0),
            (false, true, 0.0),
            (false, true, 10.0),
        ] {
            let mut nav = Navigator::new(BoardSpec::seed_board(), settings);
            let mut events = Vec::new();
            let sample = |k: u64| {
                let t = k as f64 / 300.0;
                let after_s = (t - 1.0).max(0.0);
                let angle = if swinging {
                    40f64.to_radians() / (3.0 * std::f64::consts::PI)
                        * (1.0 - (3.0 * std::f64::consts::PI * t).cos())
                } else {
                    bank_after_deg_s.to_radians() * after_s
                };
                let rate = if swinging {
                    40f64.to_radians() * (3.0 * std::f64::consts::PI * t).sin()
                } else if after_s > 0.0 {
                    bank_after_deg_s.to_radians()
                } else {
                    0.0
                };
                // Up, seen from a board banked by `angle` about x.
                let up = Vector3::new(0.0, angle.sin(), angle.cos());
                // A whisper of noise, so that the still board's differences are not zero.
                let wobble = 1e-4 * (((k * 7919) % 13) as f64 - 6.0);
                Reading::Si(SiSample {
                    seq: k,
                    t_s: t,
                    accel_body_m_s2: up * STANDARD_GRAVITY_M_S2,
                    gyro_body_rad_s: Vector3::new(rate + wobble, wobble, -wobble) + offset,
                    mag_body_ut: None,
                    temp_c: None,
                })
            };
            nav.command(Command::NullStart);
            for k in 0..300 {
                nav.process(&sample(k), &mut events);
            }
            let null = nav.command(Command::NullStop);
            if wait {
                for k in 300..600 {
                    nav.process(&sample(k), &mut events);
                }
            }
            let started = nav.command(Command::Initialize);
            let (in_motion, tilt_deg) = started
                .iter()
                .find_map(|e| match e {
                    NavEvent::Filter(FilterEvent::Started {
                        in_motion,
                        tilt_deg,
                        ..
                    }) => Some((*in_motion, *tilt_deg)),
                    _ => None,
                })
                .expect("the filter started");
            if swinging {
                assert!(
                    matches!(
                        null[0],
                        NavEvent::NullMoved {
                            samples: 300,
                            stillness: stillness::Stillness::Moved { .. }
                        }
                    ),
                    "{null:?}"
                );
                assert!(nav.front.null_means().is_none());
                let m = in_motion.expect("a start in motion");
                assert!((m.gyro_bias_sigma_deg_s - 1.0).abs() < 1e-9, "{m:?}");
                // The window's forces turned into its last sample's frame: the board's last
                // bank, 8.5°, give or take the offset's 2 °/s turned over the second (the
                // plain mean says 4.2°, forces turned the wrong way about 0°).
                let last_bank_deg = (40f64.to_radians() / (3.0 * std::f64::consts::PI)
                    * (1.0 - (3.0 * std::f64::consts::PI * 299.0 / 300.0).cos()))
                .to_degrees();
                assert!(
                    (tilt_deg - last_bank_deg).abs() < 1.5,
                    "{tilt_deg} against {last_bank_deg}"
                );
            } else {
                let NavEvent::NullFinished {
                    offsets: NullOffsets::Si { gyro_rad_s, .. },
                    ..
                } = null[0]
                else {
                    panic!("{null:?}");
                };
                assert!((gyro_rad_s - offset).norm() < 1e-3, "{gyro_rad_s}");
                assert_eq!(in_motion, None, "waited {wait}");
                let bank_deg = bank_after_deg_s * 599.0 / 300.0 - bank_after_deg_s;
                let bank_deg = if wait { bank_deg } else { 0.0 };
                assert!(
                    (tilt_deg - bank_deg).abs() < 0.05,
                    "{tilt_deg} against {bank_deg}"
                );
            }
        }
    }
}
