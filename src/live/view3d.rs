//! The 3D view of a trip: an orbit camera (mouse and touch), and a glow
//! renderer that draws the turtles as translucent flat-shaded meshes, the
//! legs, the splay endpoints and the station markers inside an egui paint
//! callback. The scene's buffers are uploaded once per geometry change;
//! each frame only sends the camera, the colours and a few marker lines.
//!
//! Without a GL context (tests, benchmarks) the same camera projects the
//! stations and legs with egui shapes, so the view still shows something
//! and can be clicked.

use std::sync::{Arc, Mutex};

use egui::{Color32, Pos2, Rect, Sense, Stroke, Ui, Vec2};
use glam::{Mat4, Vec3, Vec4};
use serde::{Deserialize, Serialize};

use super::model::{Geometry, Scene, TurtleStatus};

/// The camera: orbits its target, or stands at it looking out.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    /// What the camera looks at (east, north, up).
    pub target: [f32; 3],
    /// Azimuth of the eye seen from the target, degrees from north.
    pub yaw_deg: f32,
    /// Elevation of the eye seen from the target (90: plan view).
    pub pitch_deg: f32,
    /// Eye to target, metres.
    pub distance_m: f32,
    /// Stand at the target and look out (the "look from the station" view).
    pub from_station: bool,
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            target: [0.0; 3],
            yaw_deg: 200.0,
            pitch_deg: 35.0,
            distance_m: 40.0,
            from_station: false,
        }
    }
}

const FOV_Y: f32 = 50.0;

impl Camera {
    /// From target toward the eye.
    fn back(&self) -> Vec3 {
        let (y, p) = (self.yaw_deg.to_radians(), self.pitch_deg.to_radians());
        Vec3::new(y.sin() * p.cos(), y.cos() * p.cos(), p.sin())
    }

    /// Screen right, in world coordinates.
    fn right(&self) -> Vec3 {
        let y = self.yaw_deg.to_radians();
        Vec3::new(-y.cos(), y.sin(), 0.0)
    }

    /// The eye position.
    pub fn eye(&self) -> Vec3 {
        let t = Vec3::from_array(self.target);
        if self.from_station {
            t
        } else {
            t + self.back() * self.distance_m
        }
    }

    /// World to camera space.
    pub fn view_from_world(&self) -> Mat4 {
        let forward = -self.back();
        let up = self.right().cross(forward);
        glam::camera::rh::view::look_to_mat4(self.eye(), forward, up)
    }

    /// World to clip space for a viewport of this aspect ratio.
    pub fn clip_from_world(&self, aspect: f32, scene_radius: f32) -> Mat4 {
        let (near, far) = if self.from_station {
            (0.05, (scene_radius * 4.0).max(100.0))
        } else {
            (
                (self.distance_m * 0.01).max(0.02),
                self.distance_m * 4.0 + scene_radius * 4.0 + 10.0,
            )
        };
        glam::camera::rh::proj::opengl::perspective(FOV_Y.to_radians(), aspect.max(0.01), near, far)
            * self.view_from_world()
    }

    /// Turns the camera (drag).
    pub fn orbit(&mut self, delta: Vec2) {
        let s = if self.from_station { -0.25 } else { 0.4 };
        self.yaw_deg = (self.yaw_deg - delta.x * s).rem_euclid(360.0);
        self.pitch_deg = (self.pitch_deg + delta.y * s).clamp(-90.0, 90.0);
    }

    /// Moves the target in the screen plane (drag with the right button or
    /// two fingers); `delta` in points, `height` the viewport's.
    pub fn pan(&mut self, delta: Vec2, height: f32) {
        let per_point = if self.from_station {
            0.01
        } else {
            2.0 * self.distance_m * (FOV_Y.to_radians() / 2.0).tan() / height.max(1.0)
        };
        let forward = -self.back();
        let up = self.right().cross(forward);
        let t = Vec3::from_array(self.target) - self.right() * delta.x * per_point
            + up * delta.y * per_point;
        self.target = t.to_array();
    }

    /// Zooms by a factor (> 1 nearer).
    pub fn zoom(&mut self, factor: f32) {
        if factor.is_finite() && factor > 0.0 {
            self.distance_m = (self.distance_m / factor).clamp(0.2, 100_000.0);
        }
    }

    /// Frames a box: looks at its centre from far enough to see all of it.
    pub fn fit(&mut self, lo: [f64; 3], hi: [f64; 3]) {
        let (lo, hi) = (
            Vec3::new(lo[0] as f32, lo[1] as f32, lo[2] as f32),
            Vec3::new(hi[0] as f32, hi[1] as f32, hi[2] as f32),
        );
        let r = ((hi - lo).length() / 2.0).max(2.0);
        self.target = ((lo + hi) / 2.0).to_array();
        self.distance_m = r / (FOV_Y.to_radians() / 2.0).sin() * 1.1;
        self.from_station = false;
    }

    /// Plan view, north up.
    pub fn top(&mut self) {
        self.yaw_deg = 180.0;
        self.pitch_deg = 90.0;
        self.from_station = false;
    }

    /// Profile view, across the trip's longer horizontal extent.
    pub fn side(&mut self, bounds: Option<([f64; 3], [f64; 3])>) {
        let along_east = bounds.is_none_or(|(lo, hi)| hi[0] - lo[0] >= hi[1] - lo[1]);
        self.yaw_deg = if along_east { 180.0 } else { 90.0 };
        self.pitch_deg = 0.0;
        self.from_station = false;
    }

    /// Stands at a station.
    pub fn look_from(&mut self, p: [f64; 3]) {
        self.target = [p[0] as f32, p[1] as f32, p[2] as f32];
        self.from_station = true;
    }

    /// Where a world point lands in `rect`, if in front of the camera.
    pub fn project(&self, clip_from_world: &Mat4, rect: Rect, p: [f64; 3]) -> Option<Pos2> {
        let c = *clip_from_world * Vec4::new(p[0] as f32, p[1] as f32, p[2] as f32, 1.0);
        if c.w <= 1e-6 {
            return None;
        }
        let n = c.truncate() / c.w;
        if n.z < -1.0 || n.z > 1.0 {
            return None;
        }
        Some(Pos2::new(
            rect.left() + (n.x + 1.0) / 2.0 * rect.width(),
            rect.top() + (1.0 - n.y) / 2.0 * rect.height(),
        ))
    }
}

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

/// One frame's worth of drawing orders, moved into the paint callback.
pub struct FrameDraw {
    geometry: Arc<Geometry>,
    clip_from_world: Mat4,
    eye: Vec3,
    /// Turtle vertex ranges with their colours.
    turtles: Vec<(u32, u32, [f32; 4])>,
    /// The current station's splay endpoints.
    current_splays: Option<(u32, u32)>,
    /// Lines: x, y, z, r, g, b, a per vertex.
    lines: Vec<f32>,
    /// Points: x, y, z, r, g, b, a per point, drawn large.
    markers: Vec<f32>,
}

impl FrameDraw {
    /// Colours and markers for a frame.
    pub fn new(scene: &Scene, input: &ViewInput<'_>, clip_from_world: Mat4, eye: Vec3) -> Self {
        let g = scene.geometry.clone();
        let rgba = |c: Color32, a: f32| {
            let [r, g, b, _] = c.to_normalized_gamma_f32();
            [r, g, b, a]
        };
        let current_index = input.current.and_then(|c| {
            scene
                .stations
                .binary_search_by(|s| s.name.as_str().cmp(c))
                .ok()
        });
        let turtles = g
            .turtle_ranges
            .iter()
            .filter_map(|&(i, first, count)| {
                let s = scene.stations.get(i)?;
                // The trip in view in front; the rest of the cave behind it.
                let a = if Some(i) == current_index {
                    0.55
                } else if s.in_trip {
                    0.28
                } else {
                    0.12
                };
                let c = if Some(i) == current_index && s.status == TurtleStatus::Overlaps {
                    Color32::from_rgb(120, 230, 160)
                } else {
                    status_color(s.status)
                };
                Some((first, count, rgba(c, a)))
            })
            .collect();
        let current_splays = current_index.and_then(|ci| {
            g.splay_ranges
                .iter()
                .find(|(i, _, _)| *i == ci)
                .map(|&(_, f, n)| (f, n))
        });
        let mut lines = Vec::new();
        let mut line = |a: [f64; 3], b: [f64; 3], c: [f32; 4]| {
            for p in [a, b] {
                lines.extend_from_slice(&[p[0] as f32, p[1] as f32, p[2] as f32]);
                lines.extend_from_slice(&c);
            }
        };
        for a in input.arrows {
            let tip = [
                a.from[0] + a.dir[0] * a.length_m,
                a.from[1] + a.dir[1] * a.length_m,
                a.from[2] + a.dir[2] * a.length_m,
            ];
            line(a.from, tip, rgba(a.color, 1.0));
            // Arrow head: two short strokes back from the tip.
            let d = Vec3::new(a.dir[0] as f32, a.dir[1] as f32, a.dir[2] as f32);
            let side = d.any_orthonormal_vector();
            for s in [side, -side] {
                let back = (-d * 0.3 + s * 0.15) * a.length_m as f32;
                let end = [
                    tip[0] + back.x as f64,
                    tip[1] + back.y as f64,
                    tip[2] + back.z as f64,
                ];
                line(tip, end, rgba(a.color, 1.0));
            }
        }
        if let Some((_, from, to)) = scene.latest_shot
            && input.flash > 0.0
        {
            line(from, to, [1.0, 1.0, 0.4, input.flash]);
        }
        let mut markers = Vec::new();
        for (i, s) in scene.stations.iter().enumerate() {
            let Some(p) = s.position else { continue };
            let c = if Some(i) == current_index {
                rgba(Color32::from_rgb(255, 230, 80), 1.0)
            } else if s.in_trip {
                rgba(status_color(s.status), 1.0)
            } else {
                rgba(status_color(s.status), 0.45)
            };
            markers.extend_from_slice(&[p[0] as f32, p[1] as f32, p[2] as f32]);
            markers.extend_from_slice(&c);
        }
        FrameDraw {
            geometry: g,
            clip_from_world,
            eye,
            turtles,
            current_splays,
            lines,
            markers,
        }
    }
}

/// The GL side: programs and buffers, living as long as the window.
pub struct Renderer {
    mesh_program: glow::Program,
    line_program: glow::Program,
    mesh_vao: glow::VertexArray,
    mesh_vbo: glow::Buffer,
    point_vao: glow::VertexArray,
    point_vbo: glow::Buffer,
    leg_vao: glow::VertexArray,
    leg_vbo: glow::Buffer,
    dyn_vao: glow::VertexArray,
    dyn_vbo: glow::Buffer,
    uploaded: Option<u64>,
    counts: (i32, i32, i32),
}

use eframe::glow::{self, HasContext as _};

const MESH_VS: &str = r#"
in vec3 a_pos;
in vec3 a_normal;
uniform mat4 u_clip_from_world;
out vec3 v_normal;
out vec3 v_pos;
void main() {
    v_normal = a_normal;
    v_pos = a_pos;
    gl_Position = u_clip_from_world * vec4(a_pos, 1.0);
}
"#;
const MESH_FS: &str = r#"
in vec3 v_normal;
in vec3 v_pos;
uniform vec4 u_color;
uniform vec3 u_eye;
out vec4 out_color;
void main() {
    vec3 l = normalize(u_eye - v_pos);
    float shade = 0.35 + 0.65 * abs(dot(normalize(v_normal), l));
    out_color = vec4(u_color.rgb * shade * u_color.a, u_color.a);
}
"#;
const LINE_VS: &str = r#"
in vec3 a_pos;
in vec4 a_color;
uniform mat4 u_clip_from_world;
uniform vec4 u_tint;
uniform float u_point_size;
out vec4 v_color;
void main() {
    v_color = a_color * u_tint;
    gl_Position = u_clip_from_world * vec4(a_pos, 1.0);
    gl_PointSize = u_point_size;
}
"#;
const LINE_FS: &str = r#"
in vec4 v_color;
out vec4 out_color;
void main() {
    out_color = vec4(v_color.rgb * v_color.a, v_color.a);
}
"#;

/// Why the renderer could not be set up.
#[derive(Debug, thiserror::Error)]
#[error("3D view: {0}")]
pub struct RendererError(String);

/// Compiles and links a shader program.
///
/// # Safety
/// `gl` must be the current context of the thread (egui's paint callback
/// runs with it current).
unsafe fn program(
    gl: &glow::Context,
    header: &str,
    vs: &str,
    fs: &str,
) -> Result<glow::Program, RendererError> {
    // SAFETY: the caller guarantees `gl` is current; every object used is
    // created here from it.
    unsafe {
        let p = gl.create_program().map_err(RendererError)?;
        let mut shaders = Vec::new();
        for (kind, src) in [(glow::VERTEX_SHADER, vs), (glow::FRAGMENT_SHADER, fs)] {
            let s = gl.create_shader(kind).map_err(RendererError)?;
            gl.shader_source(s, &format!("{header}{src}"));
            gl.compile_shader(s);
            if !gl.get_shader_compile_status(s) {
                return Err(RendererError(gl.get_shader_info_log(s)));
            }
            gl.attach_shader(p, s);
            shaders.push(s);
        }
        gl.link_program(p);
        if !gl.get_program_link_status(p) {
            return Err(RendererError(gl.get_program_info_log(p)));
        }
        for s in shaders {
            gl.detach_shader(p, s);
            gl.delete_shader(s);
        }
        Ok(p)
    }
}

impl Renderer {
    /// Compiles the shaders and makes the buffers.
    pub fn new(gl: &glow::Context) -> Result<Renderer, RendererError> {
        let version = eframe::egui_glow::ShaderVersion::get(gl);
        if !version.is_new_shader_interface() {
            return Err(RendererError(format!(
                "needs GLSL 1.40 or GLSL ES 3.00, the driver offers {version:?}"
            )));
        }
        let header = format!(
            "{}{}",
            version.version_declaration(),
            if version.is_embedded() {
                "precision highp float;\n"
            } else {
                ""
            }
        );
        // SAFETY: called from egui's paint callback, where `gl` is the
        // current context; the objects are created from it and kept with it.
        unsafe {
            let mesh_program = program(gl, &header, MESH_VS, MESH_FS)?;
            let line_program = program(gl, &header, LINE_VS, LINE_FS)?;
            let mk = |p: glow::Program, layout: &[(&str, i32)]| -> Result<_, RendererError> {
                let vao = gl.create_vertex_array().map_err(RendererError)?;
                let vbo = gl.create_buffer().map_err(RendererError)?;
                gl.bind_vertex_array(Some(vao));
                gl.bind_buffer(glow::ARRAY_BUFFER, Some(vbo));
                let stride: i32 = layout.iter().map(|(_, n)| n * 4).sum();
                let mut offset = 0;
                for (name, n) in layout {
                    if let Some(loc) = gl.get_attrib_location(p, name) {
                        gl.enable_vertex_attrib_array(loc);
                        gl.vertex_attrib_pointer_f32(loc, *n, glow::FLOAT, false, stride, offset);
                    }
                    offset += n * 4;
                }
                gl.bind_vertex_array(None);
                Ok((vao, vbo))
            };
            let (mesh_vao, mesh_vbo) = mk(mesh_program, &[("a_pos", 3), ("a_normal", 3)])?;
            let (point_vao, point_vbo) = mk(line_program, &[("a_pos", 3)])?;
            let (leg_vao, leg_vbo) = mk(line_program, &[("a_pos", 3)])?;
            let (dyn_vao, dyn_vbo) = mk(line_program, &[("a_pos", 3), ("a_color", 4)])?;
            Ok(Renderer {
                mesh_program,
                line_program,
                mesh_vao,
                mesh_vbo,
                point_vao,
                point_vbo,
                leg_vao,
                leg_vbo,
                dyn_vao,
                dyn_vbo,
                uploaded: None,
                counts: (0, 0, 0),
            })
        }
    }

    fn upload(&mut self, gl: &glow::Context, g: &Geometry) {
        // SAFETY: `gl` is current (paint callback); the buffers are ours,
        // made from this context, and the data slices live through the call.
        unsafe {
            for (vbo, data) in [
                (self.mesh_vbo, &g.turtle_vertices),
                (self.point_vbo, &g.splay_points),
                (self.leg_vbo, &g.leg_lines),
            ] {
                gl.bind_buffer(glow::ARRAY_BUFFER, Some(vbo));
                gl.buffer_data_u8_slice(glow::ARRAY_BUFFER, bytes(data), glow::STATIC_DRAW);
            }
            gl.bind_buffer(glow::ARRAY_BUFFER, None);
        }
        self.counts = (
            (g.turtle_vertices.len() / 6) as i32,
            (g.splay_points.len() / 3) as i32,
            (g.leg_lines.len() / 3) as i32,
        );
        self.uploaded = Some(g.generation);
    }

    /// Draws a frame into the callback's viewport.
    pub fn paint(&mut self, gl: &glow::Context, info: &egui::PaintCallbackInfo, f: &FrameDraw) {
        if self.uploaded != Some(f.geometry.generation) {
            self.upload(gl, &f.geometry);
        }
        let _ = info;
        let m = f.clip_from_world.to_cols_array();
        // SAFETY: `gl` is current (paint callback); every program, VAO and
        // buffer bound was made from it, and the draw ranges are within the
        // uploaded buffers (they come from the same Geometry).
        unsafe {
            gl.enable(glow::PROGRAM_POINT_SIZE);
            gl.enable(glow::DEPTH_TEST);
            gl.depth_func(glow::LEQUAL);
            gl.depth_mask(true);
            gl.clear_depth_f32(1.0);
            gl.clear(glow::DEPTH_BUFFER_BIT);
            gl.enable(glow::BLEND);
            gl.blend_func(glow::ONE, glow::ONE_MINUS_SRC_ALPHA);

            // Legs, splay endpoints, markers: opaque, writing depth.
            gl.use_program(Some(self.line_program));
            let loc = |n: &str| gl.get_uniform_location(self.line_program, n);
            gl.uniform_matrix_4_f32_slice(loc("u_clip_from_world").as_ref(), false, &m);
            let tint = loc("u_tint");
            let size = loc("u_point_size");
            // Attribute 1 (colour) is absent for these buffers: constant.
            let color_loc = gl.get_attrib_location(self.line_program, "a_color");
            let constant = |rgba: [f32; 4]| {
                if let Some(c) = color_loc {
                    gl.disable_vertex_attrib_array(c);
                    gl.vertex_attrib_4_f32(c, rgba[0], rgba[1], rgba[2], rgba[3]);
                }
            };
            gl.uniform_4_f32(tint.as_ref(), 1.0, 1.0, 1.0, 1.0);
            gl.uniform_1_f32(size.as_ref(), 2.0);
            gl.bind_vertex_array(Some(self.leg_vao));
            constant([0.95, 0.95, 0.95, 1.0]);
            gl.draw_arrays(glow::LINES, 0, self.counts.2);
            gl.bind_vertex_array(Some(self.point_vao));
            constant([0.55, 0.6, 0.7, 1.0]);
            gl.draw_arrays(glow::POINTS, 0, self.counts.1);
            if let Some((first, n)) = f.current_splays {
                gl.uniform_1_f32(size.as_ref(), 4.0);
                constant([1.0, 0.9, 0.35, 1.0]);
                gl.draw_arrays(glow::POINTS, first as i32, n as i32);
            }
            gl.bind_vertex_array(Some(self.dyn_vao));
            gl.bind_buffer(glow::ARRAY_BUFFER, Some(self.dyn_vbo));
            if let Some(c) = color_loc {
                gl.enable_vertex_attrib_array(c);
            }
            gl.buffer_data_u8_slice(glow::ARRAY_BUFFER, bytes(&f.markers), glow::STREAM_DRAW);
            gl.uniform_1_f32(size.as_ref(), 9.0);
            gl.draw_arrays(glow::POINTS, 0, (f.markers.len() / 7) as i32);
            gl.buffer_data_u8_slice(glow::ARRAY_BUFFER, bytes(&f.lines), glow::STREAM_DRAW);
            gl.line_width(1.0);
            gl.draw_arrays(glow::LINES, 0, (f.lines.len() / 7) as i32);

            // Turtles: translucent, depth-tested but not writing depth.
            gl.depth_mask(false);
            gl.use_program(Some(self.mesh_program));
            let loc = |n: &str| gl.get_uniform_location(self.mesh_program, n);
            gl.uniform_matrix_4_f32_slice(loc("u_clip_from_world").as_ref(), false, &m);
            gl.uniform_3_f32(loc("u_eye").as_ref(), f.eye.x, f.eye.y, f.eye.z);
            let color = loc("u_color");
            gl.bind_vertex_array(Some(self.mesh_vao));
            for (first, count, c) in &f.turtles {
                gl.uniform_4_f32(color.as_ref(), c[0], c[1], c[2], c[3]);
                gl.draw_arrays(glow::TRIANGLES, *first as i32, *count as i32);
            }
            gl.bind_vertex_array(None);
            gl.bind_buffer(glow::ARRAY_BUFFER, None);
            gl.use_program(None);
            gl.depth_mask(true);
            gl.disable(glow::DEPTH_TEST);
        }
    }

    /// Frees the GL objects.
    pub fn destroy(&self, gl: &glow::Context) {
        // SAFETY: `gl` is the context the objects were made from (eframe's
        // on_exit passes it); they are not used after this.
        unsafe {
            gl.delete_program(self.mesh_program);
            gl.delete_program(self.line_program);
            for (vao, vbo) in [
                (self.mesh_vao, self.mesh_vbo),
                (self.point_vao, self.point_vbo),
                (self.leg_vao, self.leg_vbo),
                (self.dyn_vao, self.dyn_vbo),
            ] {
                gl.delete_vertex_array(vao);
                gl.delete_buffer(vbo);
            }
        }
    }
}

fn bytes(v: &[f32]) -> &[u8] {
    bytemuck::cast_slice(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plan_view_puts_north_up_and_east_right() {
        let mut c = Camera::default();
        c.top();
        let m = c.clip_from_world(1.0, 10.0);
        let rect = Rect::from_min_size(Pos2::ZERO, Vec2::splat(100.0));
        let centre = c.project(&m, rect, [0.0, 0.0, 0.0]).unwrap();
        let north = c.project(&m, rect, [0.0, 5.0, 0.0]).unwrap();
        let east = c.project(&m, rect, [5.0, 0.0, 0.0]).unwrap();
        assert!(north.y < centre.y - 1.0, "{north:?} {centre:?}");
        assert!(east.x > centre.x + 1.0, "{east:?} {centre:?}");
    }

    #[test]
    fn fit_frames_the_whole_box() {
        let mut c = Camera::default();
        c.fit([-50.0, -10.0, -5.0], [150.0, 30.0, 5.0]);
        let m = c.clip_from_world(1.5, 100.0);
        let rect = Rect::from_min_size(Pos2::ZERO, Vec2::new(150.0, 100.0));
        for p in [
            [-50.0, -10.0, -5.0],
            [150.0, 30.0, 5.0],
            [150.0, -10.0, 5.0],
        ] {
            let s = c.project(&m, rect, p).expect("in front");
            assert!(rect.contains(s), "{p:?} at {s:?}");
        }
    }
}
