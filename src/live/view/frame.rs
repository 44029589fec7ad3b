//! What one frame of the 3D view draws besides the scene: the colour of a
//! turtle's standing, the arrows of the findings shown, and the frame's
//! input ([`ViewInput`]). Shared by the view's input side (`view3d`) and
//! its renderer (`render`), which otherwise do not import each other's
//! parts. Plain values; nothing here draws.

use egui::Color32;

use crate::live::scene::TurtleStatus;
use crate::live::state::Shown;

/// Colour of a turtle by its standing.
pub fn status_color(s: TurtleStatus) -> Color32 {
    match s {
        TurtleStatus::Overlaps => Color32::from_rgb(70, 190, 120),
        TurtleStatus::Isolated => Color32::from_rgb(240, 70, 60),
        TurtleStatus::Sparse => Color32::from_rgb(240, 180, 50),
        TurtleStatus::Bare => Color32::from_rgb(150, 150, 160),
        TurtleStatus::Unchecked => Color32::from_rgb(120, 160, 230),
        TurtleStatus::OutOfScope => Color32::from_rgb(105, 110, 125),
    }
}

/// An arrow to draw from a station (a finding's aim).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arrow {
    /// Where it starts: the station, world coordinates in metres.
    pub from: [f64; 3],
    /// Unit direction.
    pub dir: [f64; 3],
    /// Length, metres.
    pub length_m: f64,
    /// Colour.
    pub color: Color32,
}

/// Everything one frame of the view needs beyond the scene.
pub struct ViewInput<'a> {
    /// The station the surveyor is at (highlighted).
    pub current: Option<&'a str>,
    /// The station whose shots are listed (outlined).
    pub selected: Option<&'a str>,
    /// How bright the newest shot flashes, 0 to 1.
    pub flash: f32,
    /// Arrows of the findings shown.
    pub arrows: &'a [Arrow],
    /// The turtles, the reconstructed model (when the scene has one) or
    /// both.
    pub shown: Shown,
}
