//! Visualisation: the only part of the program that imports Rerun.
//!
//! - [`cockpit`]: pure geometry of the artificial horizon and compass (seed §5.3.1);
//! - [`attitude_view`]: the 3D attitude view's fixed geometry (board model, level reference);
//! - [`events`]: the navigation's structured events in words;
//! - [`paths`]: the recording's entity paths;
//! - [`blueprint`]: the default layout stored in the recording;
//! - [`logger`]: navigation records → Rerun entities; [`mode_series`]: each mode's series;
//! - [`sink`]: where the recording goes (viewer, file, memory);
//! - [`allan_plot`]: the log–log Allan curves of `allan --save`.

pub mod allan_plot;
pub mod attitude_view;
pub mod blueprint;
pub mod cockpit;
pub mod columns;
pub mod events;
pub mod logger;
pub mod mode_series;
pub mod paths;
pub mod sink;
