//! The 3D view of a trip: input (drag, pinch, wheel, a tap on a station),
//! the station labels (decluttered, see [`labels`]) and rings drawn over
//! the GL, the label over each untied piece of the network (drawn beside
//! the cave, see [`crate::live::scene::PieceView`]), the full name of the station under the pointer, the hint on
//! how to move the view after a hover pause, and the paint callback that
//! hands the frame to the [`Renderer`] (the turtles, the reconstructed
//! model, or both: [`ViewInput::shown`]).
//!
//! Without a GL context (tests, benchmarks) the camera projects the
//! stations and legs with egui shapes, and the reconstructed model as a
//! flat-shaded egui mesh, so the view still shows something and can be
//! clicked.

use std::collections::BTreeSet;
use std::sync::{Arc, Mutex};

use egui::{Color32, Pos2, Rect, Sense, Stroke, Ui, Vec2};

pub use super::camera::Camera;
pub use super::frame::{Arrow, ViewInput, status_color};
use super::labels::{self, Wanted};
pub use super::render::{FrameDraw, Renderer, RendererError};
use crate::live::scene::TurtleStatus;
use crate::live::scene::{ReconstructedView, Scene};

/// What the 3D view reports back to the app.
#[derive(Debug, Default)]
pub struct ViewOutput {
    /// A station was clicked.
    pub clicked_station: Option<String>,
    /// The surveyor moved the camera (stop framing the trip by itself).
    pub moved: bool,
    /// The station labels drawn, with where (points).
    pub labels: Vec<(String, Rect)>,
    /// The triangles of the reconstructed model drawn (0: none).
    pub model_triangles: usize,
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
    let response = ui.allocate_rect(rect, Sense::click_and_drag());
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
    let model = scene.reconstructed.as_ref().filter(|_| input.shown.model());
    out.model_triangles = model.map_or(0, |m| m.triangles);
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
            if let Some(m) = model {
                model_ui(&painter, camera, &clip_from_world, rect, m);
            }
            // Shapes: legs and stations (cheap at any survey size).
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
    // The current station's ring, the one in view's, wall stations.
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
    }
    out.labels = labels_ui(&painter, rect, scene, input, &screen);
    pieces_ui(&painter, camera, &clip_from_world, rect, scene);
    // The station under the pointer (or the last touch): its full name.
    let hover = response.hover_pos().and_then(|h| {
        screen
            .iter()
            .map(|(i, p)| (*i, *p, p.distance(h)))
            .filter(|(_, _, d)| *d < 28.0)
            .min_by(|a, b| a.2.total_cmp(&b.2))
    });
    if let Some((i, p, _)) = hover {
        let s = &scene.stations[i];
        let text = format!("{} · {} splays", s.name, s.splays);
        plate(
            &painter,
            rect,
            p,
            &text,
            ui.style().text_styles[&egui::TextStyle::Body].size,
        );
    }
    // How to move the view, only after the pointer has rested on it for a
    // while (never where the last touch was), in the view's own corner.
    let rested = ui.input(|i| {
        !i.any_touches()
            && i.pointer.is_still()
            && i.pointer.time_since_last_movement() > HINT_AFTER_S
    });
    if response.hovered() && hover.is_none() && !response.dragged() {
        if rested {
            let font = egui::FontId::proportional(13.0);
            let text = "drag: turn · right-drag or two fingers: pan · wheel or pinch: zoom";
            let galley = painter.layout_no_wrap(text.into(), font, Color32::from_gray(210));
            let at = Pos2::new(rect.left() + 8.0, rect.bottom() - 8.0 - galley.size().y);
            painter.rect_filled(
                Rect::from_min_size(at, galley.size()).expand(4.0),
                4.0,
                Color32::from_black_alpha(180),
            );
            painter.galley(at, galley, Color32::from_gray(210));
        } else {
            ui.ctx()
                .request_repaint_after(std::time::Duration::from_secs_f32(HINT_AFTER_S));
        }
    }
    out
}

/// The reconstructed model without GL: its triangles projected, each
/// shaded by how squarely it faces the eye, translucent (not sorted).
fn model_ui(
    painter: &egui::Painter,
    camera: &Camera,
    clip_from_world: &glam::Mat4,
    rect: Rect,
    m: &ReconstructedView,
) {
    let eye = camera.eye();
    let mut mesh = egui::Mesh::default();
    for t in m.vertices.chunks_exact(18) {
        let p = |k: usize| [t[k * 6] as f64, t[k * 6 + 1] as f64, t[k * 6 + 2] as f64];
        let (Some(a), Some(b), Some(c)) = (
            camera.project(clip_from_world, rect, p(0)),
            camera.project(clip_from_world, rect, p(1)),
            camera.project(clip_from_world, rect, p(2)),
        ) else {
            continue;
        };
        let n = glam::Vec3::new(t[3], t[4], t[5]);
        let to_eye = (eye - glam::Vec3::new(t[0], t[1], t[2])).normalize_or_zero();
        let shade = 0.35 + 0.65 * n.dot(to_eye).abs();
        let v = |c: f32| (c * shade) as u8;
        let colour = Color32::from_rgba_unmultiplied(v(210.0), v(190.0), v(160.0), 150);
        let i = mesh.vertices.len() as u32;
        for at in [a, b, c] {
            mesh.colored_vertex(at, colour);
        }
        mesh.add_triangle(i, i + 1, i + 2);
    }
    painter.add(egui::Shape::mesh(mesh));
}

/// Seconds the pointer rests on the view before its hint shows.
const HINT_AFTER_S: f32 = 1.2;

/// A name plate beside a station, kept inside the view.
fn plate(painter: &egui::Painter, rect: Rect, at: Pos2, text: &str, size: f32) {
    let galley = painter.layout_no_wrap(
        text.to_string(),
        egui::FontId::proportional(size),
        Color32::WHITE,
    );
    let s = galley.size();
    let mut r = Rect::from_min_size(Pos2::new(at.x + 14.0, at.y - 14.0 - s.y), s);
    if r.right() > rect.right() - 4.0 {
        r = r.translate(Vec2::new(-(s.x + 28.0), 0.0));
    }
    if r.top() < rect.top() + 4.0 {
        r = r.translate(Vec2::new(0.0, s.y + 28.0));
    }
    painter.rect_filled(
        r.expand(5.0),
        5.0,
        Color32::from_rgba_unmultiplied(20, 24, 32, 235),
    );
    painter.rect_stroke(
        r.expand(5.0),
        5.0,
        Stroke::new(1.0, Color32::from_gray(160)),
        egui::StrokeKind::Outside,
    );
    painter.galley(r.min, galley, Color32::WHITE);
}

/// Draws the station labels that have room (see [`labels`]); returns them.
/// Over each untied piece, drawn beside the cave: a label saying its
/// position in the cave is unknown, above the middle of its box.
fn pieces_ui(
    painter: &egui::Painter,
    camera: &Camera,
    clip_from_world: &glam::Mat4,
    rect: Rect,
    scene: &Scene,
) {
    let font = egui::FontId::proportional(14.0);
    let colour = Color32::from_rgb(255, 150, 110);
    for p in scene.pieces.iter().filter(|p| !p.tied) {
        let Some((lo, hi)) = p.bounds else { continue };
        let top = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, hi[2]];
        let Some(at) = camera.project(clip_from_world, rect, top) else {
            continue;
        };
        let galley = painter.layout_no_wrap(p.label(), font.clone(), colour);
        let r = Rect::from_center_size(at - Vec2::new(0.0, 14.0), galley.size());
        painter.rect_filled(r.expand(2.0), 3.0, Color32::from_black_alpha(170));
        painter.galley(r.min, galley, colour);
    }
}

fn labels_ui(
    painter: &egui::Painter,
    rect: Rect,
    scene: &Scene,
    input: &ViewInput<'_>,
    screen: &[(usize, Pos2)],
) -> Vec<(String, Rect)> {
    let font = egui::FontId::proportional(14.0);
    let mut near: BTreeSet<&str> = BTreeSet::new();
    for s in [input.current, input.selected].into_iter().flatten() {
        near.insert(s);
        if let Some(n) = scene.neighbours.get(s) {
            near.extend(n.iter().map(String::as_str));
        }
    }
    let alarmed: BTreeSet<&str> = scene
        .check
        .iter()
        .flat_map(|c| &c.report.findings)
        .filter(|f| f.kind.is_alarm() && f.kind != crate::geometry::checks::FindingKind::Split)
        .filter_map(|f| f.stations.first().map(String::as_str))
        .chain(
            scene
                .stations
                .iter()
                .filter(|s| s.status == TurtleStatus::Isolated)
                .map(|s| s.name.as_str()),
        )
        .collect();
    let colour = |i: usize| Color32::from_gray(if scene.stations[i].in_trip { 235 } else { 150 });
    let mut galleys = std::collections::HashMap::new();
    let wanted: Vec<Wanted> = screen
        .iter()
        .map(|&(i, at)| {
            let s = &scene.stations[i];
            let name = s.name.as_str();
            let rank = if Some(name) == input.current {
                0
            } else if Some(name) == input.selected {
                1
            } else if alarmed.contains(name) {
                2
            } else if near.contains(name) {
                3
            } else if s.in_trip {
                4
            } else {
                5
            };
            let galley = painter.layout_no_wrap(s.name.clone(), font.clone(), colour(i));
            let size = galley.size();
            galleys.insert(i, galley);
            Wanted {
                index: i,
                at,
                size,
                always: rank <= 3,
                rank: (rank, -s.last_shot),
            }
        })
        .collect();
    let placed = labels::place(wanted, rect);
    let mut out = Vec::with_capacity(placed.len());
    for (i, r) in placed {
        if let Some(g) = galleys.remove(&i) {
            painter.rect_filled(r.expand(1.0), 3.0, Color32::from_black_alpha(140));
            painter.galley(r.min, g, colour(i));
            out.push((scene.stations[i].name.clone(), r));
        }
    }
    out
}
