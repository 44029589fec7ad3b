//! What the simulated device measures: a list of shots in the order the
//! surveyor took them, from a survey file, a synthetic cave or a recording.
//!
//! A scenario shot is a reading as the device would take it (distance,
//! azimuth as read, inclination, roll). Turning it into packets is the
//! device model's job ([`crate::device`]).

/// One shot as the surveyor took it.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioShot {
    /// Station the shot was taken from (as the source names it).
    pub from: String,
    /// Station it was aimed at, for a leg shot; `None` for a splay.
    pub to: Option<String>,
    /// Distance in metres.
    pub distance_m: f64,
    /// Azimuth in degrees as read by the device (no declination applied).
    pub azimuth_deg: f64,
    /// Inclination in degrees.
    pub inclination_deg: f64,
    /// Roll in degrees.
    pub roll_deg: f64,
    /// Taken with the backsight option (sets the vector's reverse bit).
    pub backsight: bool,
}

impl ScenarioShot {
    /// A leg (aimed at a station, possibly its own `from` for a zero-shot),
    /// not a splay.
    pub fn is_leg(&self) -> bool {
        self.to.is_some()
    }

    /// A splay from `from`.
    pub fn splay(from: &str, distance_m: f64, azimuth_deg: f64, inclination_deg: f64) -> Self {
        ScenarioShot {
            from: from.to_string(),
            to: None,
            distance_m,
            azimuth_deg,
            inclination_deg,
            roll_deg: 0.0,
            backsight: false,
        }
    }
}
