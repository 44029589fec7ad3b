//! The 3D view's GL side: a glow renderer that draws the turtles and the
//! reconstructed model (either or both) as translucent flat-shaded
//! meshes, the legs, the splay endpoints and the station markers inside
//! an egui paint callback. The scene's buffers are uploaded once per
//! geometry change, the model's once per model; each frame only sends the
//! camera, the colours and a few marker lines ([`FrameDraw`]).

use std::sync::Arc;

use egui::Color32;
use glam::{Mat4, Vec3};

use super::frame::{ViewInput, status_color};
use crate::live::scene::{ReconstructedView, Scene, SceneGeometry, TurtleStatus};

/// One frame's worth of drawing orders, moved into the paint callback.
pub struct FrameDraw {
    geometry: Arc<SceneGeometry>,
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
    /// The reconstructed model, when shown.
    model: Option<Arc<ReconstructedView>>,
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
            .filter(|_| input.shown.turtles())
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
            model: scene.reconstructed.clone().filter(|_| input.shown.model()),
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
    model_vao: glow::VertexArray,
    model_vbo: glow::Buffer,
    /// The reconstructed model uploaded (its job and offset), and its
    /// vertices.
    model_uploaded: Option<(u64, [f64; 3])>,
    model_count: i32,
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
            let (model_vao, model_vbo) = mk(mesh_program, &[("a_pos", 3), ("a_normal", 3)])?;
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
                model_vao,
                model_vbo,
                model_uploaded: None,
                model_count: 0,
                uploaded: None,
                counts: (0, 0, 0),
            })
        }
    }

    fn upload(&mut self, gl: &glow::Context, g: &SceneGeometry) {
        let (vertices, points) = (g.turtle_vertex_count(), g.splay_point_count());
        // SAFETY: `gl` is current (paint callback); the buffers are ours,
        // made from this context, each sized for the stations' parts
        // written one after another into it, and the data slices live
        // through the call.
        unsafe {
            // The stations' parts packed in their order (what the scene's
            // ranges count in).
            let pack = |vbo, floats: usize, parts: &mut dyn Iterator<Item = &[f32]>| {
                gl.bind_buffer(glow::ARRAY_BUFFER, Some(vbo));
                gl.buffer_data_size(glow::ARRAY_BUFFER, (floats * 4) as i32, glow::STATIC_DRAW);
                let mut at = 0;
                for p in parts.filter(|p| !p.is_empty()) {
                    gl.buffer_sub_data_u8_slice(glow::ARRAY_BUFFER, at, bytes(p));
                    at += (p.len() * 4) as i32;
                }
            };
            pack(
                self.mesh_vbo,
                vertices * 6,
                &mut g.parts.iter().map(|(_, p)| p.turtle_vertices.as_slice()),
            );
            pack(
                self.point_vbo,
                points * 3,
                &mut g.parts.iter().map(|(_, p)| p.splay_points.as_slice()),
            );
            gl.bind_buffer(glow::ARRAY_BUFFER, Some(self.leg_vbo));
            gl.buffer_data_u8_slice(glow::ARRAY_BUFFER, bytes(&g.leg_lines), glow::STATIC_DRAW);
            gl.bind_buffer(glow::ARRAY_BUFFER, None);
        }
        self.counts = (
            vertices as i32,
            points as i32,
            (g.leg_lines.len() / 3) as i32,
        );
        self.uploaded = Some(g.generation);
    }

    /// Draws a frame into the callback's viewport.
    pub fn paint(&mut self, gl: &glow::Context, info: &egui::PaintCallbackInfo, f: &FrameDraw) {
        if self.uploaded != Some(f.geometry.generation) {
            self.upload(gl, &f.geometry);
        }
        // Points are sized in pixels: scaled with the UI (View → Larger text).
        let ppp = info.pixels_per_point;
        let m = f.clip_from_world.to_cols_array();
        // SAFETY: `gl` is current (paint callback); every program, VAO and
        // buffer bound was made from it, and the draw ranges are within the
        // uploaded buffers (they come from the same SceneGeometry).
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
            gl.uniform_1_f32(size.as_ref(), 2.0 * ppp);
            gl.bind_vertex_array(Some(self.leg_vao));
            constant([0.95, 0.95, 0.95, 1.0]);
            gl.draw_arrays(glow::LINES, 0, self.counts.2);
            gl.bind_vertex_array(Some(self.point_vao));
            constant([0.55, 0.6, 0.7, 1.0]);
            gl.draw_arrays(glow::POINTS, 0, self.counts.1);
            if let Some((first, n)) = f.current_splays {
                gl.uniform_1_f32(size.as_ref(), 4.0 * ppp);
                constant([1.0, 0.9, 0.35, 1.0]);
                gl.draw_arrays(glow::POINTS, first as i32, n as i32);
            }
            gl.bind_vertex_array(Some(self.dyn_vao));
            gl.bind_buffer(glow::ARRAY_BUFFER, Some(self.dyn_vbo));
            if let Some(c) = color_loc {
                gl.enable_vertex_attrib_array(c);
            }
            gl.buffer_data_u8_slice(glow::ARRAY_BUFFER, bytes(&f.markers), glow::STREAM_DRAW);
            gl.uniform_1_f32(size.as_ref(), 9.0 * ppp);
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
            if let Some(m) = &f.model {
                if self.model_uploaded != Some((m.job, m.offset)) {
                    gl.bind_buffer(glow::ARRAY_BUFFER, Some(self.model_vbo));
                    gl.buffer_data_u8_slice(
                        glow::ARRAY_BUFFER,
                        bytes(&m.vertices),
                        glow::STATIC_DRAW,
                    );
                    self.model_uploaded = Some((m.job, m.offset));
                    self.model_count = (m.vertices.len() / 6) as i32;
                }
                gl.bind_vertex_array(Some(self.model_vao));
                gl.uniform_4_f32(color.as_ref(), 0.82, 0.74, 0.62, 0.6);
                gl.draw_arrays(glow::TRIANGLES, 0, self.model_count);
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
                (self.model_vao, self.model_vbo),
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
