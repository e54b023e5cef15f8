//! Latitude, longitude and ellipsoidal height ↔ the world frame (ENU about an origin) on the
//! WGS-84 ellipsoid, the datum every GPS receiver reports in (NIMA TR8350.2, 3rd ed., §3):
//! geodetic → Earth-centred Earth-fixed (ECEF) → the local east-north-up frame of the origin,
//! and back. Exact (no flat-earth approximation) at any distance: the ENU frame is the tangent
//! plane at the origin, so a point 10 km away lies 7.8 m below it, as it truly does. One
//! place for the simulator's GPS, the GPS columns of an imported log and a real receiver's
//! NMEA fixes, so all three put a position at the same spot.
//!
//! Between two ENU frames ([`EnuChange`]): ENU is ECEF turned and shifted, so going from ENU
//! about one origin to ENU about another is exactly a rotation and a translation — how the
//! simulator's truth (ENU about its fixed origin) is put into the navigation's world (ENU about
//! the origin the navigation chose, `nav::frame`).
//!
//! Which fixes are plausible at all (latitude within ±90°, longitude within ±180°, not the
//! firmware placeholder 0°, 0°) is decided here too ([`plausible`]), for every source.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// WGS-84 semi-major axis, m.
pub const WGS84_A_M: f64 = 6_378_137.0;
/// WGS-84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// First eccentricity squared, e² = f (2 − f).
pub const WGS84_E2: f64 = WGS84_F * (2.0 - WGS84_F);
/// WGS-84 angular velocity of the Earth, rad/s (15.04 °/h: one turn per sidereal day).
pub const WGS84_EARTH_RATE_RAD_S: f64 = 7.292_115e-5;

/// The Earth's rotation in the local east-north-up frame at latitude `lat_deg`, rad/s:
/// Ω (0, cos φ, sin φ) — a north part a level gyro sees as its heading turns, and an up part
/// that every heading sees alike.
pub fn earth_rate_enu_rad_s(lat_deg: f64) -> Vector3<f64> {
    let (s, c) = lat_deg.to_radians().sin_cos();
    Vector3::new(0.0, c, s) * WGS84_EARTH_RATE_RAD_S
}

/// A position as latitude, longitude (degrees) and height (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geodetic {
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub alt_m: f64,
}

/// Whether a reported position can be a fix: finite, inside the coordinate ranges, and not
/// exactly 0°, 0° (what receivers and firmware print before their first fix; the real spot
/// lies in the Gulf of Guinea, where no one will test a board).
pub fn plausible(p: &Geodetic) -> bool {
    p.lat_deg.is_finite()
        && p.lon_deg.is_finite()
        && p.alt_m.is_finite()
        && p.lat_deg.abs() <= 90.0
        && p.lon_deg.abs() <= 180.0
        && (p.lat_deg, p.lon_deg) != (0.0, 0.0)
}

/// Radius of curvature in the prime vertical, N(φ), m.
pub fn normal_radius_m(lat_deg: f64) -> f64 {
    let s = lat_deg.to_radians().sin();
    WGS84_A_M / (1.0 - WGS84_E2 * s * s).sqrt()
}

/// Radius of curvature in the meridian, M(φ), m: metres per radian of latitude.
pub fn meridian_radius_m(lat_deg: f64) -> f64 {
    let s = lat_deg.to_radians().sin();
    WGS84_A_M * (1.0 - WGS84_E2) / (1.0 - WGS84_E2 * s * s).powf(1.5)
}

/// Earth-centred, Earth-fixed coordinates of `p`, m.
pub fn ecef_m(p: &Geodetic) -> Vector3<f64> {
    let (sl, cl) = p.lat_deg.to_radians().sin_cos();
    let (so, co) = p.lon_deg.to_radians().sin_cos();
    let n = normal_radius_m(p.lat_deg);
    Vector3::new(
        (n + p.alt_m) * cl * co,
        (n + p.alt_m) * cl * so,
        (n * (1.0 - WGS84_E2) + p.alt_m) * sl,
    )
}

/// The geodetic position of ECEF coordinates: longitude directly, latitude and height by
/// fixed-point iteration on φ = atan(z / (p (1 − e² N/(N + h)))), which converges to below a
/// micrometre in four steps anywhere above the Earth's centre region (Hofmann-Wellenhof,
/// *GNSS*, §10.2.1); eight are taken.
pub fn geodetic_of_ecef(x: &Vector3<f64>) -> Geodetic {
    let lon = x.y.atan2(x.x);
    let p = x.xy().norm();
    let mut lat = x.z.atan2(p * (1.0 - WGS84_E2));
    let mut h = 0.0;
    for _ in 0..8 {
        let n = normal_radius_m(lat.to_degrees());
        let (s, c) = lat.sin_cos();
        // Height along the normal; near the poles from z, where p/cos φ loses precision.
        h = if c.abs() > 1e-3 {
            p / c - n
        } else {
            x.z / s - n * (1.0 - WGS84_E2)
        };
        lat = x.z.atan2(p * (1.0 - WGS84_E2 * n / (n + h)));
    }
    Geodetic {
        lat_deg: lat.to_degrees(),
        lon_deg: lon.to_degrees(),
        alt_m: h,
    }
}

/// The rotation taking ECEF vectors to east, north, up at `origin`.
fn enu_from_ecef(origin: &Geodetic) -> Matrix3<f64> {
    let (sl, cl) = origin.lat_deg.to_radians().sin_cos();
    let (so, co) = origin.lon_deg.to_radians().sin_cos();
    Matrix3::new(-so, co, 0.0, -sl * co, -sl * so, cl, cl * co, cl * so, sl)
}

/// East, north, up of `p` about `origin`, m.
pub fn enu_about(origin: &Geodetic, p: &Geodetic) -> Vector3<f64> {
    enu_from_ecef(origin) * (ecef_m(p) - ecef_m(origin))
}

/// The position at `enu_m` (east, north, up) about `origin`: the inverse of [`enu_about`].
pub fn geodetic_at(origin: &Geodetic, enu_m: &Vector3<f64>) -> Geodetic {
    geodetic_of_ecef(&(ecef_m(origin) + enu_from_ecef(origin).transpose() * enu_m))
}

/// The exact change of coordinates from ENU about `from` to ENU about `to`:
/// x_to = R x_from + d, with R = E_to E_fromᵀ and d = E_to (ecef(from) − ecef(to)) (E: the
/// ECEF → ENU rotation of each origin). For origins metres apart R turns by metres / 6400 km
/// (a microradian) and d is the origins' offset; both are kept, not approximated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnuChange {
    pub rotation: Matrix3<f64>,
    /// The same rotation as a quaternion (for attitudes: to_from_body = turn · from_from_body).
    pub turn: UnitQuaternion<f64>,
    pub offset_m: Vector3<f64>,
}

impl EnuChange {
    pub fn between(from: &Geodetic, to: &Geodetic) -> Self {
        let e_to = enu_from_ecef(to);
        let rotation = e_to * enu_from_ecef(from).transpose();
        Self {
            rotation,
            turn: UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rotation)),
            offset_m: e_to * (ecef_m(from) - ecef_m(to)),
        }
    }

    /// A position: rotated and shifted.
    pub fn point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * p + self.offset_m
    }

    /// A direction or a velocity: rotated only.
    pub fn vector(&self, v: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_earth_rate_is_all_north_at_the_equator_and_all_up_at_the_pole() {
        let eq = earth_rate_enu_rad_s(0.0);
        assert!((eq - Vector3::new(0.0, WGS84_EARTH_RATE_RAD_S, 0.0)).norm() < 1e-18);
        let pole = earth_rate_enu_rad_s(90.0);
        assert!((pole - Vector3::new(0.0, 0.0, WGS84_EARTH_RATE_RAD_S)).norm() < 1e-18);
        // 15.04 °/h whatever the latitude; at 47.4° N, 10.18 °/h north and 11.07 °/h up.
        let zurich = earth_rate_enu_rad_s(47.4);
        let deg_h = |v: f64| v.to_degrees() * 3600.0;
        assert!((deg_h(zurich.norm()) - 15.041).abs() < 1e-3);
        assert!(
            (deg_h(zurich.y) - 10.181).abs() < 1e-3,
            "{}",
            deg_h(zurich.y)
        );
        assert!(
            (deg_h(zurich.z) - 11.072).abs() < 1e-3,
            "{}",
            deg_h(zurich.z)
        );
    }

    const ETH: Geodetic = Geodetic {
        lat_deg: 47.3763,
        lon_deg: 8.5477,
        alt_m: 470.0,
    };

    #[test]
    fn ecef_of_known_points() {
        // On the equator at the prime meridian: the semi-major axis along x.
        let e = ecef_m(&Geodetic {
            lat_deg: 0.0,
            lon_deg: 0.0,
            alt_m: 0.0,
        });
        assert!((e - Vector3::new(WGS84_A_M, 0.0, 0.0)).norm() < 1e-6);
        // The north pole: the semi-minor axis b = a (1 − f) = 6 356 752.314 m along z.
        let n = ecef_m(&Geodetic {
            lat_deg: 90.0,
            lon_deg: 0.0,
            alt_m: 0.0,
        });
        assert!(
            n.xy().norm() < 1e-6 && (n.z - 6_356_752.314_245).abs() < 1e-3,
            "{n}"
        );
        // An independent implementation's figure for Zurich (pymap3d 3.x,
        // `geodetic2ecef(47.3763, 8.5477, 470.0)`).
        let z = ecef_m(&ETH);
        let expected = Vector3::new(4_279_250.538_676, 643_180.874_686, 4_670_541.323_949);
        assert!((z - expected).norm() < 1e-5, "{z} vs {expected}");
    }

    #[test]
    fn there_and_back_everywhere() {
        for &(lat, lon, alt) in &[
            (47.3763, 8.5477, 470.0),
            (-33.9, 151.2, 20.0),
            (89.9999, -120.0, 3000.0),
            (-89.5, 179.9, -50.0),
            (0.0, -179.99, 0.0),
        ] {
            let o = Geodetic {
                lat_deg: lat,
                lon_deg: lon,
                alt_m: alt,
            };
            let g = geodetic_of_ecef(&ecef_m(&o));
            assert!(
                (g.lat_deg - lat).abs() < 1e-10 && (g.alt_m - alt).abs() < 1e-6,
                "{g:?}"
            );
            let enu = Vector3::new(-3000.0, 12_000.0, 150.0);
            let back = enu_about(&o, &geodetic_at(&o, &enu));
            assert!((back - enu).norm() < 1e-6, "{back:?} at {o:?}");
        }
    }

    #[test]
    fn a_degree_of_latitude_and_the_curvature_below_the_tangent_plane() {
        // One degree north of 47.38°: the meridian arc, 111.18 km, and the Earth curving away.
        let north = enu_about(
            &ETH,
            &Geodetic {
                lat_deg: ETH.lat_deg + 1.0,
                ..ETH
            },
        );
        let arc = meridian_radius_m(ETH.lat_deg + 0.5) * 1f64.to_radians();
        assert!((north.y - arc).abs() < 20.0, "{} vs {arc}", north.y);
        assert!(north.x.abs() < 1e-6);
        // 10 km east at constant height: d²/2R ≈ 7.85 m below the tangent plane.
        let lon_step = (10_000.0 / (normal_radius_m(ETH.lat_deg) * 47.3763f64.to_radians().cos()))
            .to_degrees();
        let east = enu_about(
            &ETH,
            &Geodetic {
                lon_deg: ETH.lon_deg + lon_step,
                ..ETH
            },
        );
        assert!(
            (east.x - 10_000.0).abs() < 1.0 && (east.z + 7.85).abs() < 0.05,
            "{east}"
        );
    }

    #[test]
    fn a_change_of_origin_is_the_geodesy_of_every_point() {
        // A second origin 300 m east, 2 km north and 15 m up of the first (on the ellipsoid's
        // curve, not the tangent plane): any point's ENU about it is what the rigid change says.
        let other = geodetic_at(&ETH, &Vector3::new(300.0, 2000.0, 15.0));
        let change = EnuChange::between(&ETH, &other);
        for enu in [
            Vector3::zeros(),
            Vector3::new(300.0, 2000.0, 15.0),
            Vector3::new(-5000.0, 12_000.0, -40.0),
        ] {
            let exact = enu_about(&other, &geodetic_at(&ETH, &enu));
            assert!((change.point(&enu) - exact).norm() < 1e-6, "{enu}");
        }
        // The origin of `other` is at zero; the rotation is a rotation, by the arc between the
        // origins over the Earth's radius: 2.02 km / 6.37 Mm = 0.32 mrad.
        assert!(change.point(&Vector3::new(300.0, 2000.0, 15.0)).norm() < 1e-6);
        let r = change.rotation;
        assert!((r * r.transpose() - Matrix3::identity()).norm() < 1e-12);
        let angle = ((r.trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos();
        assert!((angle - 2022.0 / 6.37e6).abs() < 0.1e-4, "{angle}");
        // A velocity is turned, not shifted.
        let v = Vector3::new(10.0, 0.0, 0.0);
        assert!((change.vector(&v).norm() - 10.0).abs() < 1e-9);
        assert!((change.vector(&v) - v).norm() < 10.0 * 3.3e-4);
        assert!(change.vector(&Vector3::zeros()).norm() == 0.0);
        assert!((change.turn.to_rotation_matrix().into_inner() - r).norm() < 1e-12);
    }

    #[test]
    fn placeholders_and_impossible_positions_are_not_fixes() {
        let p = |lat_deg, lon_deg| Geodetic {
            lat_deg,
            lon_deg,
            alt_m: 0.0,
        };
        assert!(plausible(&ETH));
        assert!(!plausible(&p(0.0, 0.0)));
        assert!(!plausible(&p(91.0, 8.0)));
        assert!(!plausible(&p(47.0, 181.0)));
        assert!(!plausible(&p(f64::NAN, 8.0)));
        assert!(plausible(&p(0.0, 8.0)));
    }
}
