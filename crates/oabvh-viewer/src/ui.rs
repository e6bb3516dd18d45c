//! The egui panel: settings the user changes, figures the viewer reports.

use oabvh::{Builder, HullKind};
use oabvh_render::{colormap_lut, CostMetric, Mode};

/// Settings the panel edits.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Normals, cost or boxes (brute force is its own toggle).
    pub mode: Mode,
    /// Trace the first `brute_triangles` triangles by brute force instead.
    pub brute: bool,
    /// How many triangles brute force traces.
    pub brute_triangles: u32,
    /// What the cost map counts.
    pub metric: CostMetric,
    /// Tint climb-out tests red.
    pub climb_out: bool,
    /// The push-to-origin phase.
    pub push_to_origin: bool,
    /// Hull kind of the hierarchy.
    pub hull: HullKind,
    /// Builder of the hierarchy.
    pub builder: Builder,
    /// Node whose subtree is traced.
    pub root: u32,
    /// Boxes mode: show only this depth below the root.
    pub boxes_depth: Option<u32>,
    /// Traced pixels per window pixel along each axis.
    pub resolution: f32,
    /// The path field.
    pub path: String,
}

/// Figures of the current scene and frame.
#[derive(Clone, Debug, Default)]
pub struct Figures {
    /// Mesh name.
    pub name: String,
    /// Triangles in the mesh.
    pub triangles: usize,
    /// Nodes of the hierarchy.
    pub nodes: usize,
    /// Depth of the hierarchy.
    pub depth: usize,
    /// Build time.
    pub build_ms: f64,
    /// SAH cost.
    pub sah_cost: f64,
    /// Smoothed frame time.
    pub frame_ms: f64,
    /// Trace time of the last frame.
    pub trace_ms: f64,
    /// Rays of the last frame.
    pub rays: u64,
    /// Tests per ray of the last frame.
    pub node_tests_per_ray: f64,
    /// Triangle tests per ray of the last frame.
    pub tri_tests_per_ray: f64,
    /// Top of the colour scale of the last frame.
    pub scale_max: u32,
    /// Depth of the traced root.
    pub root_depth: u32,
    /// The adapter.
    pub device: String,
    /// Traced size.
    pub traced: (u32, u32),
}

/// What the panel asks the viewer to do, besides changing settings.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Requests {
    /// Open the path field's file.
    pub open: bool,
    /// Frame the mesh.
    pub frame: bool,
    /// Reset the camera.
    pub reset: bool,
    /// Write a screenshot.
    pub screenshot: bool,
    /// Go to the root's parent / first / second child.
    pub parent: bool,
    /// Go to the first child.
    pub child0: bool,
    /// Go to the second child.
    pub child1: bool,
}

fn legend(ui: &mut egui::Ui, title: &str, max: u32) {
    let lut = colormap_lut();
    ui.label(title);
    let (rect, _) = ui.allocate_exact_size(egui::vec2(220.0, 14.0), egui::Sense::hover());
    let painter = ui.painter_at(rect);
    let n = 64;
    for i in 0..n {
        let c = lut[i * 255 / (n - 1)];
        let x0 = rect.left() + rect.width() * i as f32 / n as f32;
        let x1 = rect.left() + rect.width() * (i + 1) as f32 / n as f32;
        painter.rect_filled(
            egui::Rect::from_min_max(
                egui::pos2(x0, rect.top()),
                egui::pos2(x1 + 0.5, rect.bottom()),
            ),
            0.0,
            egui::Color32::from_rgb(c[0], c[1], c[2]),
        );
    }
    ui.horizontal(|ui| {
        ui.label("0");
        ui.add_space(80.0);
        ui.label(format!("{}", max / 2));
        ui.add_space(60.0);
        ui.label(format!("{max}"));
    });
}

/// Draws the panel; returns the requests made this frame.
pub fn panel(
    ui: &mut egui::Ui,
    s: &mut Settings,
    f: &Figures,
    busy: Option<(&str, f32)>,
    error: Option<&str>,
) -> Requests {
    let mut r = Requests::default();
    egui::Window::new("oabvh")
        .default_pos(egui::pos2(8.0, 8.0))
        .default_width(260.0)
        .resizable(false)
        .show(ui.ctx(), |ui| {
            ui.label(egui::RichText::new(&f.name).strong());
            ui.label(format!(
                "{} triangles, {} nodes, depth {}",
                f.triangles, f.nodes, f.depth
            ));
            ui.label(format!(
                "build {:.1} ms, SAH cost {:.2}",
                f.build_ms, f.sah_cost
            ));
            if let Some((what, p)) = busy {
                ui.label(what);
                ui.add(egui::ProgressBar::new(p).show_percentage());
            }
            if let Some(e) = error {
                ui.colored_label(egui::Color32::from_rgb(255, 110, 110), e);
            }
            ui.separator();
            let fps = if f.frame_ms > 0.0 {
                1e3 / f.frame_ms
            } else {
                0.0
            };
            ui.label(format!("{:.1} ms/frame, {fps:.1} FPS", f.frame_ms));
            ui.label(format!(
                "trace {:.1} ms, {:.2} Mrays/s at {}x{}",
                f.trace_ms,
                f.rays as f64 / (f.trace_ms * 1e3).max(1e-9),
                f.traced.0,
                f.traced.1
            ));
            ui.label(format!(
                "{:.1} node + {:.1} tri tests per ray",
                f.node_tests_per_ray, f.tri_tests_per_ray
            ));
            ui.small(&f.device);
            ui.separator();
            ui.horizontal(|ui| {
                ui.label("mode");
                for m in [Mode::Normals, Mode::Cost, Mode::Boxes] {
                    ui.selectable_value(&mut s.mode, m, m.name());
                }
            });
            ui.checkbox(&mut s.brute, "brute force (no hierarchy)");
            if s.brute {
                let n = f.triangles.max(1) as u32;
                ui.add(
                    egui::Slider::new(&mut s.brute_triangles, 1..=n)
                        .logarithmic(true)
                        .text("triangles"),
                );
            }
            if s.mode == Mode::Cost && !s.brute {
                ui.horizontal(|ui| {
                    ui.label("count");
                    for m in [CostMetric::All, CostMetric::Nodes, CostMetric::Triangles] {
                        ui.selectable_value(&mut s.metric, m, m.name());
                    }
                });
                ui.checkbox(&mut s.climb_out, "climb-out tests in red");
                legend(ui, "tests per pixel", f.scale_max);
            }
            if s.mode == Mode::Boxes && !s.brute {
                let mut one = s.boxes_depth.is_some();
                ui.checkbox(&mut one, "one depth only");
                if one {
                    let mut d = s.boxes_depth.unwrap_or(0);
                    ui.add(egui::Slider::new(&mut d, 0..=f.depth.max(1) as u32).text("depth"));
                    s.boxes_depth = Some(d);
                } else {
                    s.boxes_depth = None;
                    legend(ui, "hulls pierced", f.scale_max);
                }
            }
            ui.checkbox(&mut s.push_to_origin, "push to origin first");
            ui.separator();
            ui.horizontal(|ui| {
                ui.label("hull");
                ui.selectable_value(&mut s.hull, HullKind::Obb, "OBB");
                ui.selectable_value(&mut s.hull, HullKind::Aabb, "AABB");
            });
            ui.horizontal(|ui| {
                ui.label("builder");
                for b in Builder::ALL {
                    ui.selectable_value(&mut s.builder, b, b.name());
                }
            });
            ui.separator();
            let last = f.nodes.saturating_sub(1) as u32;
            ui.add(
                egui::Slider::new(&mut s.root, 0..=last.max(1))
                    .logarithmic(true)
                    .text("subtree root"),
            );
            s.root = s.root.min(last);
            ui.horizontal(|ui| {
                ui.label(format!("depth {}", f.root_depth));
                r.parent = ui.button("parent").clicked();
                r.child0 = ui.button("child 0").clicked();
                r.child1 = ui.button("child 1").clicked();
            });
            ui.separator();
            ui.add(egui::Slider::new(&mut s.resolution, 0.125..=1.0).text("resolution"));
            ui.horizontal(|ui| {
                let edit =
                    ui.add(egui::TextEdit::singleline(&mut s.path).hint_text("mesh.obj / .ply"));
                let enter = edit.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
                r.open = ui.button("open").clicked() || enter;
            });
            ui.horizontal(|ui| {
                r.frame = ui.button("frame (F)").clicked();
                r.reset = ui.button("reset (R)").clicked();
                r.screenshot = ui.button("screenshot (F12)").clicked();
            });
            ui.collapsing("controls", |ui| {
                ui.label("W A S D move, E / Space up, Q / Ctrl down, Shift faster");
                ui.label("left drag look, middle or right drag pan, wheel speed");
                ui.label("F frame the mesh, R reset, F12 screenshot, Tab panel, Esc quit");
                ui.label("drop a .obj or .ply file on the window to open it");
            });
        });
    r
}
