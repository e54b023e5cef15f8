//! The navigation's world frame and its geodetic origin (issue 11, item 2; DESIGN: "the
//! navigation owns the local frame and its geodetic origin").
//!
//! Sources deliver fixes as latitude, longitude and height on the WGS-84 ellipsoid. The
//! navigation places every fix, from whichever source, in one local east-north-up frame
//! ([`LocalFrame`]), whose origin it chooses itself: the first fix with a plausible position
//! (`geodesy::plausible`), wherever it comes in the run — during the Null, usually, so that
//! Initialize's position (0, 0, 0) is the spot of that first fix. Until a fix comes the world
//! is "about Initialize's position" with no known place on the Earth, which is all a run
//! without GPS ever has. The conversion is exact (`geodesy::enu_about`): a fix 10 km away is
//! 7.8 m below the tangent plane, as it truly is.
//!
//! The simulator's truth lives in the simulator's world (ENU about its fixed origin). Where
//! truth is compared with an estimate or drawn beside one, [`TruthInWorld`] puts it in the
//! navigation's: once the origin is known by the exact rotation and shift between the two ENU
//! frames (`geodesy::EnuChange`); before that, as before any GPS, by its offset from where the
//! truth was at Initialize.

use crate::geodesy::{EnuChange, Geodetic, enu_about, geodetic_at, plausible};
use crate::sample::{GpsFix, Truth};
use crate::source::sim::gps::SIM_ORIGIN;
use nalgebra::Vector3;

/// The navigation's local level frame: ENU about an origin chosen at the first fix.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LocalFrame {
    origin: Option<Geodetic>,
}

impl LocalFrame {
    /// Where the world's origin is on the Earth (None until the first fix).
    pub fn origin(&self) -> Option<Geodetic> {
        self.origin
    }

    /// The fix's position in the world, m; the first plausible one chooses the origin (and so
    /// lands at zero). None for a fix without a position, or with one that cannot be a fix
    /// (a placeholder 0°, 0°, a latitude beyond the poles): those never become the origin.
    pub fn place(&mut self, fix: &GpsFix) -> Option<Vector3<f64>> {
        let p = fix.position.filter(plausible)?;
        let origin = *self.origin.get_or_insert(p);
        Some(enu_about(&origin, &p))
    }

    /// Where a world position is on the Earth (None until the origin is known).
    pub fn geodetic(&self, world_m: &Vector3<f64>) -> Option<Geodetic> {
        self.origin.map(|o| geodetic_at(&o, world_m))
    }
}

/// Where a navigation would place these fixes, in order (for the sources' tests).
#[cfg(test)]
pub fn placed<'a>(fixes: impl IntoIterator<Item = &'a GpsFix>) -> Vec<Option<Vector3<f64>>> {
    let mut frame = LocalFrame::default();
    fixes.into_iter().map(|f| frame.place(f)).collect()
}

/// Puts the simulator's truth in the navigation's world.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TruthInWorld {
    /// The navigation's origin and the change from the simulator's ENU to its ENU.
    change: Option<(Geodetic, EnuChange)>,
    /// The truth's position at Initialize: the world's origin while no fix has placed it.
    at_initialize_m: Option<Vector3<f64>>,
}

impl TruthInWorld {
    /// Follow the navigation's origin (cheap when it has not changed).
    pub fn follow(&mut self, origin: Option<Geodetic>) {
        if let Some(o) = origin
            && self.change.is_none_or(|(known, _)| known != o)
        {
            self.change = Some((o, EnuChange::between(&SIM_ORIGIN, &o)));
        }
    }

    /// The navigation initialised with the board here (the first Initialize counts).
    pub fn initialized(&mut self, truth: &Truth) {
        self.at_initialize_m.get_or_insert(truth.position_world_m);
    }

    /// Whether the world's origin is on the Earth (a fix placed it), not Initialize's.
    pub fn placed(&self) -> bool {
        self.change.is_some()
    }

    /// The truth in the navigation's world.
    pub fn truth(&self, t: &Truth) -> Truth {
        match &self.change {
            Some((_, change)) => t.in_frame(change),
            None => Truth {
                position_world_m: t.position_world_m - self.at_initialize_m.unwrap_or_default(),
                ..*t
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    fn fix_at(p: Option<Geodetic>) -> GpsFix {
        GpsFix {
            t_s: 0.0,
            position: p,
            accuracy_m: 2.0,
            satellites: 8,
            nmea: vec![],
        }
    }

    #[test]
    fn the_first_plausible_fix_is_the_origin_and_later_fixes_land_at_their_offset() {
        let mut frame = LocalFrame::default();
        assert_eq!(frame.place(&fix_at(None)), None);
        // A receiver's placeholder is never the origin.
        let placeholder = Geodetic {
            lat_deg: 0.0,
            lon_deg: 0.0,
            alt_m: 0.0,
        };
        assert_eq!(frame.place(&fix_at(Some(placeholder))), None);
        assert_eq!(frame.origin(), None);
        let first = Geodetic {
            lat_deg: -33.9,
            lon_deg: 151.2,
            alt_m: 20.0,
        };
        assert_eq!(frame.place(&fix_at(Some(first))), Some(Vector3::zeros()));
        assert_eq!(frame.origin(), Some(first));
        // 1 km east, 2 km north, 30 m up of the first, on the ellipsoid: there in the world.
        let enu = Vector3::new(1000.0, 2000.0, 30.0);
        let later = geodetic_at(&first, &enu);
        let placed = frame.place(&fix_at(Some(later))).unwrap();
        assert!((placed - enu).norm() < 1e-6, "{placed}");
        // One arc-second of latitude is 30.8 m of north there (the meridian radius at 33.9° S).
        let north = Geodetic {
            lat_deg: first.lat_deg + 1.0 / 3600.0,
            ..first
        };
        let n = frame.place(&fix_at(Some(north))).unwrap();
        let arc = crate::geodesy::meridian_radius_m(first.lat_deg) * (1.0f64 / 3600.0).to_radians();
        assert!((n.y - arc).abs() < 1e-3 && n.x.abs() < 1e-6, "{n} vs {arc}");
        // The origin stays; a world position goes back to where it was on the Earth.
        assert_eq!(frame.origin(), Some(first));
        let back = frame.geodetic(&enu).unwrap();
        assert!((back.lat_deg - later.lat_deg).abs() < 1e-12);
    }

    #[test]
    fn the_truth_moves_into_the_navigations_world() {
        let truth = Truth {
            world_from_body: UnitQuaternion::identity(),
            position_world_m: Vector3::new(100.0, 50.0, 0.0),
            velocity_world_m_s: Vector3::new(0.0, 10.0, 0.0),
            temp_c: 25.0,
            sensor_bias: None,
        };
        // Before any fix: about where the truth was at Initialize.
        let mut t = TruthInWorld::default();
        t.initialized(&Truth {
            position_world_m: Vector3::new(90.0, 50.0, 0.0),
            ..truth
        });
        t.initialized(&truth); // only the first Initialize counts
        assert_eq!(
            t.truth(&truth).position_world_m,
            Vector3::new(10.0, 0.0, 0.0)
        );
        assert!(!t.placed());
        // The navigation's origin at (98, 54, 0) of the simulator's world: the truth at
        // (100, 50, 0) is 2 m east and 4 m south of it, on the same spot of the Earth.
        let origin = geodetic_at(&SIM_ORIGIN, &Vector3::new(98.0, 54.0, 0.0));
        t.follow(Some(origin));
        let moved = t.truth(&truth);
        assert!(
            (moved.position_world_m - Vector3::new(2.0, -4.0, 0.0)).norm() < 1e-3,
            "{}",
            moved.position_world_m
        );
        let exact = enu_about(&origin, &geodetic_at(&SIM_ORIGIN, &truth.position_world_m));
        assert!((moved.position_world_m - exact).norm() < 1e-6);
        // Axes 110 m apart turn by 17 µrad: the velocity and attitude turn with them.
        assert!((moved.velocity_world_m_s - truth.velocity_world_m_s).norm() < 1e-3);
        assert!(moved.world_from_body.angle() > 1e-6 && moved.world_from_body.angle() < 3e-5);
    }
}
