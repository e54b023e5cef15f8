//! Ready-made mappings for logs whose layout is known, and a guess of which one a file is.
//!
//! Each preset is written in the mapping string syntax (so it doubles as an example of it).
//! The frames are assumptions about how the logging board's axes relate to its carrier; each is
//! explained beside the preset, and `preset=NAME,frame=…` replaces one that does not fit.

use super::mapping::ColumnMap;
use super::spec::{ImportSpec, Layout};
use std::io::Read;
use std::path::Path;

/// The presets by name, as `--preset` takes them (case-insensitive): typed, so that a
/// preset never goes through a `preset=NAME,…` string on its way from the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PresetName {
    Xio,
    Euroc,
    GnssInsSim,
}

impl PresetName {
    /// The preset's entry in [`PRESETS`] (listed in the order of the names: a test checks).
    pub fn preset(self) -> &'static Preset {
        &PRESETS[self as usize]
    }

    pub fn as_str(self) -> &'static str {
        self.preset().name
    }

    /// The preset's import description.
    pub fn spec(self) -> ImportSpec {
        let p = self.preset();
        ImportSpec {
            name: p.name.to_string(),
            // The built-in strings parse (a test checks every one): not a fault of any data.
            map: ColumnMap::parse(p.mapping)
                .unwrap_or_else(|e| panic!("the built-in preset {}: {e}", p.name)),
            layout: p.layout,
        }
    }
}

impl std::fmt::Display for PresetName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A preset: its name, a line for `--help`, its layout and mapping.
pub struct Preset {
    pub id: PresetName,
    pub name: &'static str,
    pub help: &'static str,
    pub layout: Layout,
    pub mapping: &'static str,
}

/// Every preset, in the order `--help` lists them.
pub const PRESETS: &[Preset] = &[
    Preset {
        id: PresetName::Xio,
        name: "xio",
        help: "x-io Technologies CSV (NGIMU/x-IMU3 export): 'Time (s)', 'Gyroscope X (deg/s)'…, \
               'Accelerometer X (g)'…, optional 'Magnetometer X (uT)'…; board frame x forward, \
               y left, z up",
        layout: Layout::File,
        // x-io's boards have their axes printed on the case, and x-io's own AHRS (Fusion)
        // defaults to the NWU convention: at zero orientation x points north, y west, z up; a
        // board lying flat reads +1 g on z. With x taken as the direction of travel that is
        // FLU (x forward, y left, z up). Assumed, not documented per product: a board mounted
        // otherwise needs `preset=xio,frame=…`.
        mapping: "time=Time (s):s,\
                  gyro=[Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s)]:deg/s,\
                  accel=[Accelerometer X (g),Accelerometer Y (g),Accelerometer Z (g)]:g,\
                  mag?=[Magnetometer X (uT),Magnetometer Y (uT),Magnetometer Z (uT)]:uT,\
                  frame=flu",
    },
    Preset {
        id: PresetName::Euroc,
        name: "euroc",
        help: "EuRoC/ASL imu0/data.csv: ns timestamps, rad/s, m/s^2; ADIS16448 frame x up, \
               y right, z forward (the cameras' viewing direction)",
        layout: Layout::File,
        // The ADIS16448 frame S of the EuRoC MAV is not level: at rest it reads about +8 to
        // +9.8 m/s² on x (x points up), and the cam0 extrinsics (sensor.yaml, T_BS) put the
        // camera's optical axis along +z_S and the image's right along +y_S. So x up, y right,
        // z forward: `urf`. The header line starts with '#', so it is a comment; the columns
        // are taken by number.
        mapping: "time=1:ns,gyro=2..4:rad/s,accel=5..7:m/s2,frame=urf",
    },
    Preset {
        id: PresetName::GnssInsSim,
        name: "gnss-ins-sim",
        help: "gnss-ins-sim output DIRECTORY: time.csv, accel-0.csv, gyro-0.csv [, mag-0.csv, \
               gps-0.csv + gps_time.csv]; units from the headers; body frame x forward, y right, \
               z down",
        layout: Layout::GnssInsSimDir,
        // gnss-ins-sim's body frame is FRD (its navigation frame is NED); a level board at rest
        // reads −9.8 m/s² on z. Units are taken from each file's header, as the simulator
        // writes them (deg/s or rad/s, m/s^2, uT; GPS latitude and longitude in deg or rad).
        mapping: "time=1,accel=2..4,gyro=5..7,mag?=8..10,frame=frd",
    },
];

/// The presets' names.
pub fn names() -> Vec<&'static str> {
    PRESETS.iter().map(|p| p.name).collect()
}

/// A preset by name (case-insensitive).
pub fn preset(name: &str) -> Option<ImportSpec> {
    let p = PRESETS
        .iter()
        .find(|p| p.name.eq_ignore_ascii_case(name.trim()))?;
    Some(p.id.spec())
}

/// "  xio           x-io Technologies CSV …" lines for `--help`.
pub fn help_text() -> String {
    PRESETS
        .iter()
        .map(|p| {
            format!(
                "  {:<14}{}\n",
                p.name,
                p.help.split_whitespace().collect::<Vec<_>>().join(" ")
            )
        })
        .collect()
}

/// The preset a path looks like, from the directory's files or the file's first lines.
pub fn detect_preset(path: &Path) -> Option<PresetName> {
    if path.is_dir() {
        let has = |f: &str| path.join(f).is_file();
        return (has("time.csv") && has("accel-0.csv") && has("gyro-0.csv"))
            .then_some(PresetName::GnssInsSim);
    }
    let mut head = Vec::with_capacity(4096);
    super::lines::open_log(path)
        .ok()?
        .take(4096)
        .read_to_end(&mut head)
        .ok()?;
    let head = String::from_utf8_lossy(&head);
    if head.contains("w_RS_S_x") && head.contains("a_RS_S_x") {
        Some(PresetName::Euroc)
    } else if head.contains("Gyroscope X (deg/s)") && head.contains("Accelerometer X (g)") {
        Some(PresetName::Xio)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_parses_and_round_trips() {
        for p in PRESETS {
            let spec = preset(p.name).unwrap_or_else(|| panic!("{} does not parse", p.name));
            assert_eq!(ColumnMap::parse(&spec.map.to_string()).unwrap(), spec.map);
            assert!(help_text().contains(p.name));
            assert_eq!(p.id.spec(), spec);
            assert_eq!(p.id.preset().name, p.name);
            let value = clap::ValueEnum::to_possible_value(&p.id).unwrap();
            assert_eq!(value.get_name(), p.name, "--preset takes the preset's name");
        }
        assert!(preset("XIO").is_some());
        assert!(preset("unknown").is_none());
    }

    #[test]
    fn detection() {
        let dir = tempfile::tempdir().unwrap();
        let euroc = dir.path().join("data.csv");
        std::fs::write(
            &euroc,
            "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],\
             a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n",
        )
        .unwrap();
        assert_eq!(detect_preset(&euroc), Some(PresetName::Euroc));
        let xio = dir.path().join("x.csv");
        std::fs::write(
            &xio,
            "Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),\
             Accelerometer X (g),Accelerometer Y (g),Accelerometer Z (g)\n",
        )
        .unwrap();
        assert_eq!(detect_preset(&xio), Some(PresetName::Xio));
        assert_eq!(detect_preset(dir.path()), None);
        for f in ["time.csv", "accel-0.csv", "gyro-0.csv"] {
            std::fs::write(dir.path().join(f), "").unwrap();
        }
        assert_eq!(detect_preset(dir.path()), Some(PresetName::GnssInsSim));
        assert_eq!(detect_preset(&dir.path().join("missing.csv")), None);
    }
}
