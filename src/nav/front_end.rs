//! The navigation's front end, run once per record whatever modes follow: the sensor model
//! (temperature compensation, null offsets, ticks → SI), the Null's averaging, and the watch
//! on the converter's rails (seed §5.3.2, the first stage of `f_handle_Buf()`).

use super::NavEvent;
use super::nulling::Nuller;
use super::sensor_model::SensorModel;
use super::stillness::Window;
use crate::board::{BoardSpec, CHANNEL_COUNT, CHANNELS};
use crate::consts::STANDARD_GRAVITY_M_S2;
use crate::sample::{RawSample, Reading, SiSample};
use nalgebra::Vector3;

pub struct FrontEnd {
    sensors: SensorModel,
    nuller: Nuller,
    /// The running Null's rates, forces and field in SI, to tell whether the board was still
    /// during it.
    null_window: Window,
    /// Whether a Null assumes the board level (the seed's procedure) or only still.
    level_null: bool,
    /// The last Null's means in the corrected units (specific force, rate).
    null_means: Option<(Vector3<f64>, Vector3<f64>)>,
    /// The converter's top code, and the channels already reported at a rail.
    max_ticks: u16,
    at_rail_reported: [bool; CHANNEL_COUNT],
}

impl FrontEnd {
    pub fn new(board: BoardSpec, level_null: bool) -> Self {
        let max_ticks = board.adc.max_ticks();
        Self {
            sensors: SensorModel::new(board),
            nuller: Nuller::default(),
            null_window: Window::default(),
            level_null,
            null_means: None,
            max_ticks,
            at_rail_reported: [false; CHANNEL_COUNT],
        }
    }

    pub fn nulling(&self) -> bool {
        self.nuller.is_active()
    }

    pub fn temp_ref_c(&self) -> Option<f64> {
        self.sensors.temp_ref_c()
    }

    /// How long before its time the last record's motion happened, s (`latency`).
    pub fn latency_s(&self) -> f64 {
        self.sensors.latency_s()
    }

    /// The last Null's mean specific force and rate, as the records now read them.
    pub fn null_means(&self) -> Option<(Vector3<f64>, Vector3<f64>)> {
        self.null_means
    }

    pub fn null_start(&mut self) -> NavEvent {
        self.nuller.start();
        self.null_window = Window::default();
        NavEvent::NullStarted
    }

    pub fn null_toggle_is_stop(&self) -> bool {
        self.nuller.is_active()
    }

    /// End the Null: its means become the offsets — unless the board moved while it ran
    /// (`stillness`), when a mean rate is the motion's and the offsets stay as they were (none,
    /// before a first Null), and no Null means are kept for the filter's start.
    pub fn null_stop(&mut self) -> NavEvent {
        // Without a level Null the accelerometers read without offsets to find.
        let stillness = self.null_window.verdict(!self.level_null);
        match self.nuller.finish() {
            Some(r) if stillness.moved() => {
                self.null_means = None;
                NavEvent::NullMoved {
                    samples: r.samples,
                    stillness,
                }
            }
            Some(r) => {
                let level = self.level_null.then_some(STANDARD_GRAVITY_M_S2);
                self.sensors.adopt_null(&r.means, level);
                self.null_means = Some(self.sensors.corrected_means(&r.means));
                NavEvent::NullFinished {
                    samples: r.samples,
                    offsets: self.sensors.null_offsets(),
                }
            }
            None => NavEvent::NullEmpty,
        }
    }

    /// One record to SI, averaged into a running Null.
    pub fn process(&mut self, reading: &Reading, events: &mut Vec<NavEvent>) -> SiSample {
        if let Reading::Ticks(raw) = reading {
            self.watch_rails(raw, events);
        }
        if self.nuller.is_active() {
            let channels = self.sensors.null_channels(reading);
            self.nuller.add(&channels);
            let si = self.sensors.to_si(reading);
            // As the filter's window: a record that is not a number is no evidence.
            let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
            if finite(&si.gyro_body_rad_s) && finite(&si.accel_body_m_s2) {
                let field = si.mag_body_ut.filter(finite);
                self.null_window
                    .add(&si.gyro_body_rad_s, &si.accel_body_m_s2, field.as_ref());
            }
            return si;
        }
        self.sensors.to_si(reading)
    }

    /// Report each channel the first time it reads a rail: a clipped channel's SI value is
    /// wrong from then on, and nothing else would say so.
    fn watch_rails(&mut self, raw: &RawSample, events: &mut Vec<NavEvent>) {
        for (k, &ticks) in raw.ticks.iter().enumerate() {
            if (ticks == 0 || ticks >= self.max_ticks) && !self.at_rail_reported[k] {
                self.at_rail_reported[k] = true;
                events.push(NavEvent::AtRail {
                    channel: CHANNELS[k],
                    ticks,
                });
            }
        }
    }
}
