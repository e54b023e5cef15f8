//! Reading version 1: it stored a GPS fix's position as east, north, up (m) about the source's
//! own origin, which the file does not name — the simulator's fixed origin for a simulated
//! run, the first fix for a serial receiver or an imported log. Version 2 stores latitude,
//! longitude and height, as every source now delivers them; a version-1 fix is turned into
//! those here, so that the navigation places it like any other (`nav::frame`).
//!
//! The origin of a version-1 file, decided at its first fix with a position:
//! - a simulated recording (`truth = yes`): the simulator's origin, exactly;
//! - else the first fix's own GGA position, less its stored offset (zero: that fix was the
//!   origin) — a serial receiver's recording, to GGA's 2 cm;
//! - else (an imported log's column fixes carry no sentences) the origin is not known: the
//!   simulator's stands in, and a Warn note says so. The fixes keep their shape and their
//!   places relative to each other (the navigation's world is the same), only the map puts
//!   them somewhere else on the Earth.

use crate::geodesy::{Geodetic, geodetic_at};
use crate::nmea::parse::{NmeaSentence, parse_sentence};
use crate::sample::GpsFix;
use crate::source::sim::gps::SIM_ORIGIN;
use nalgebra::Vector3;

/// The conversion state of a version-1 file's fixes.
#[derive(Debug, Clone, Copy)]
pub(super) struct V1Fixes {
    simulated: bool,
    origin: Option<Geodetic>,
}

impl V1Fixes {
    pub(super) fn new(simulated: bool) -> Self {
        Self {
            simulated,
            origin: None,
        }
    }

    /// Turn the fix's stored east, north, up into latitude, longitude and height; returns a
    /// note's text when the origin had to be a stand-in.
    pub(super) fn upgrade(&mut self, fix: &mut GpsFix) -> Option<String> {
        let raw = fix.position?;
        let enu = Vector3::new(raw.lat_deg, raw.lon_deg, raw.alt_m);
        let mut note = None;
        let origin = *self.origin.get_or_insert_with(|| {
            if self.simulated {
                return SIM_ORIGIN;
            }
            match gga_position(fix) {
                Some(g) => geodetic_at(&g, &-enu),
                None => {
                    note = Some(format!(
                        "format version 1 stored the GPS fixes in east, north, up about the \
                         source's first fix without its latitude and longitude: they are placed \
                         about {:.4}°, {:.4}° instead (the navigation is the same; the map shows \
                         them there)",
                        SIM_ORIGIN.lat_deg, SIM_ORIGIN.lon_deg
                    ));
                    SIM_ORIGIN
                }
            }
        });
        fix.position = Some(geodetic_at(&origin, &enu));
        note
    }
}

/// The fix's GGA position, where it has one.
fn gga_position(fix: &GpsFix) -> Option<Geodetic> {
    fix.nmea.iter().find_map(|line| match parse_sentence(line) {
        Ok(NmeaSentence::Gga(gga)) => gga.geodetic(),
        _ => None,
    })
}
