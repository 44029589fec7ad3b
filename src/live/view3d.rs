//! The 3D view of a trip: input (drag, pinch, wheel, a tap on a station),
//! the station labels and rings drawn over the GL, and the paint callback
//! that hands the frame to the [`Renderer`].
//!
//! Without a GL context (tests, benchmarks) the camera projects the
//! stations and legs with egui shapes, so the view still shows something
//! and can be clicked.

use std::sync::{Arc, Mutex};

use egui::{Color32, Pos2, Rect, Sense, Stroke, Ui, Vec2};

pub use super::camera::Camera;
pub use super::render::{FrameDraw, Renderer, RendererError};
use super::scene::Scene;
use super::scene::TurtleStatus;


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
    /// From.
    pub from: [f64; 3],
    /// Unit direction.
    pub dir: [f64; 3],
    /// Length, metres.
    pub length_m: f64,
    /// Colour.
    pub color: Color32,
}

/// What the 3D view reports back to the app.
#[derive(Debug, Default)]
pub struct ViewOutput {
    /// A station was clicked.
    pub clicked_station: Option<String>,
    /// The surveyor moved the camera (stop framing the trip by itself).
    pub moved: bool,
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
}

/// Shows the view: handles input, then paints (GL when there is a renderer).
pub fn view3d_ui(
    ui: &mut Ui,
    camera: &mut Camera,
    scene: &Scene,
    input: &ViewInput<'_>,
    renderer: Option<&Arc<Mutex<Renderer>>>,
) -> ViewOutput {
    let rect = ui.available_rect_before_wrap();
    let response = ui
        .allocate_rect(rect, Sense::click_and_drag())
        .on_hover_text("drag: turn · right-drag or two fingers: pan · wheel or pinch: zoom");
    let mut out = ViewOutput::default();
    let touch = ui.input(|i| i.multi_touch());
    let before = *camera;
    if let Some(t) = touch.filter(|_| response.hovered() || response.dragged()) {
        camera.zoom(t.zoom_delta);
        camera.pan(t.translation_delta, rect.height());
        camera.yaw_deg = (camera.yaw_deg - t.rotation_delta.to_degrees()).rem_euclid(360.0);
    } else if response.dragged_by(egui::PointerButton::Primary) && !ui.input(|i| i.modifiers.shift)
    {
        camera.orbit(response.drag_delta());
    } else if response.dragged() {
        camera.pan(response.drag_delta(), rect.height());
    }
    if response.hovered() {
        let (scroll, zoom) = ui.input(|i| (i.smooth_scroll_delta.y, i.zoom_delta()));
        camera.zoom(zoom * (scroll * 0.003).exp());
    }
    out.moved = *camera != before;
    let g = &scene.geometry;
    let radius = g.bounds.map_or(50.0, |(lo, hi)| {
        let d = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        ((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() / 2.0) as f32
    });
    let clip_from_world = camera.clip_from_world(rect.width() / rect.height().max(1.0), radius);
    // Stations on screen: for picking, labels, and the shape fallback.
    let screen: Vec<(usize, Pos2)> = scene
        .stations
        .iter()
        .enumerate()
        .filter_map(|(i, s)| Some((i, camera.project(&clip_from_world, rect, s.position?)?)))
        .collect();
    if response.clicked()
        && let Some(click) = response.interact_pointer_pos()
    {
        out.clicked_station = screen
            .iter()
            .map(|(i, p)| (*i, p.distance(click)))
            .filter(|(_, d)| *d < 28.0)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| scene.stations[i].name.clone());
    }
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 0.0, Color32::from_rgb(8, 10, 14));
    match renderer {
        Some(r) => {
            let frame = FrameDraw::new(scene, input, clip_from_world, camera.eye());
            let r = r.clone();
            let cb = eframe::egui_glow::CallbackFn::new(move |info, painter| {
                if let Ok(mut r) = r.lock() {
                    r.paint(painter.gl(), &info, &frame);
                }
            });
            painter.add(egui::PaintCallback {
                rect,
                callback: Arc::new(cb),
            });
        }
        None => {
            // Shapes: legs and stations only (cheap at any survey size).
            let pos: std::collections::HashMap<&str, Pos2> = screen
                .iter()
                .map(|(i, p)| (scene.stations[*i].name.as_str(), *p))
                .collect();
            for (a, bs) in &scene.neighbours {
                for b in bs {
                    if a < b
                        && let (Some(pa), Some(pb)) = (pos.get(a.as_str()), pos.get(b.as_str()))
                    {
                        painter.line_segment([*pa, *pb], Stroke::new(2.0, Color32::WHITE));
                    }
                }
            }
            for (i, p) in &screen {
                let s = &scene.stations[*i];
                painter.circle_filled(*p, 5.0, status_color(s.status));
            }
        }
    }
    // Station names and the current station's ring, on top of the GL.
    let font = egui::FontId::proportional(14.0);
    let many = screen.len() > 60;
    for (i, p) in &screen {
        let s = &scene.stations[*i];
        let current = Some(s.name.as_str()) == input.current;
        let selected = Some(s.name.as_str()) == input.selected;
        if current {
            painter.circle_stroke(*p, 11.0, Stroke::new(3.0, Color32::from_rgb(255, 230, 80)));
        }
        if selected && !current {
            painter.circle_stroke(*p, 9.0, Stroke::new(2.0, Color32::LIGHT_BLUE));
        }
        if s.wall {
            painter.rect_stroke(
                Rect::from_center_size(*p, Vec2::splat(12.0)),
                0.0,
                Stroke::new(2.0, Color32::from_rgb(200, 120, 255)),
                egui::StrokeKind::Middle,
            );
        }
        if !many || current || selected {
            painter.text(
                *p + Vec2::new(8.0, -8.0),
                egui::Align2::LEFT_BOTTOM,
                &s.name,
                font.clone(),
                Color32::from_gray(if s.in_trip { 235 } else { 150 }),
            );
        }
    }
    out
}

