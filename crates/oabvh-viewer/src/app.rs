//! The window: winit events in, one GPU-traced frame and the egui panel out per redraw.

use crate::camera::{FlyCamera, MoveInput};
use crate::loader::{Job, Loaded, Source};
use crate::present::Presenter;
use crate::script::{self, Step};
use crate::ui::{self, Figures, Settings};
use crate::ViewerOptions;
use oabvh::{Builder, HullKind, Mesh};
use oabvh_gpu::{FrameTotals, Gpu, GpuScene, Tracer};
use oabvh_render::{Mode, RenderOptions, Scene, ShadeParams};
use std::collections::{HashMap, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};
use winit::application::ApplicationHandler;
use winit::dpi::LogicalSize;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::{Window, WindowId};

/// Opens the viewer and runs it until the window closes (or the scripted frames end).
pub fn run(opts: ViewerOptions) -> Result<(), String> {
    let script = match &opts.script {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
            script::parse(&p.display().to_string(), &text)?
        }
        None => Vec::new(),
    };
    let event_loop = EventLoop::new().map_err(|e| {
        format!("cannot open a window: {e} (no display? `oabvh render` makes images without one)")
    })?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let mut app = App::new(opts, script);
    event_loop
        .run_app(&mut app)
        .map_err(|e| format!("window event loop: {e}"))?;
    if let Some(e) = app.fatal {
        return Err(e);
    }
    let (n, secs, trace_ms) = app.timed;
    if (app.opts.frames.is_some() || app.opts.script.is_some()) && n > 0 {
        let f = &app.figures;
        println!(
            "{}: {n} frames timed, window {}x{} traced at {}x{} on {}: {:.1} ms per frame ({:.2} FPS), trace {:.1} ms ({:.2} Mrays/s)",
            f.name,
            app.window_size.0,
            app.window_size.1,
            f.traced.0,
            f.traced.1,
            f.device,
            secs * 1e3 / n as f64,
            n as f64 / secs,
            trace_ms / n as f64,
            (f.traced.0 * f.traced.1) as f64 * n as f64 / (trace_ms * 1e3).max(1e-9),
        );
    }
    Ok(())
}

/// Everything tied to the window and the device.
struct Gfx {
    window: Arc<Window>,
    instance: wgpu::Instance,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    gpu: Gpu,
    presenter: Presenter,
    egui_ctx: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
}

impl Gfx {
    /// Follows the window's size (a minimised window keeps the old configuration).
    fn reconfigure(&mut self) {
        let size = self.window.inner_size();
        if size.width > 0 && size.height > 0 {
            self.config.width = size.width;
            self.config.height = size.height;
            self.surface.configure(&self.gpu.device, &self.config);
        }
    }
}

/// The mesh being shown, its hierarchy and its GPU buffers.
struct Active {
    scene: Scene,
    mesh: Arc<Mesh>,
    name: String,
    gscene: GpuScene,
    tracer: Tracer,
    build_ms: f64,
    builder: Builder,
    stats: oabvh::BvhStats,
    parents: Vec<u32>,
}

#[derive(Default)]
struct Mouse {
    look: bool,
    pan: bool,
    last: Option<(f64, f64)>,
}

struct App {
    opts: ViewerOptions,
    script: VecDeque<Step>,
    gfx: Option<Gfx>,
    fatal: Option<String>,
    active: Option<Active>,
    job: Option<Job>,
    error: Option<String>,
    cam: FlyCamera,
    /// Keys held and since when.
    keys: HashMap<KeyCode, Instant>,
    /// Movement keys released since the camera last moved, with how long they were held
    /// in that time: a tap shorter than a frame still moves the camera.
    released: Vec<(KeyCode, f32)>,
    last_advance: Instant,
    /// Scripted key holds: key and when to release it.
    holds: Vec<(KeyCode, Instant)>,
    mouse: Mouse,
    settings: Settings,
    figures: Figures,
    last_frame: Instant,
    frames: u32,
    /// Frames timed (after two warm-up frames with the scene ready), their seconds and
    /// their trace milliseconds.
    timed: (u32, f64, f64),
    wait_frames: u32,
    screenshot: Option<PathBuf>,
    shots: u32,
    show_panel: bool,
    window_size: (u32, u32),
    /// The last error written to stderr (each new one is, for scripts and logs).
    logged: Option<String>,
    /// The running job is the fallback to the embedded mesh: keep the error that led to it.
    fallback: bool,
}

fn key_code(name: &str) -> Option<KeyCode> {
    Some(match name.to_ascii_lowercase().as_str() {
        "w" => KeyCode::KeyW,
        "a" => KeyCode::KeyA,
        "s" => KeyCode::KeyS,
        "d" => KeyCode::KeyD,
        "q" => KeyCode::KeyQ,
        "e" => KeyCode::KeyE,
        "f" => KeyCode::KeyF,
        "r" => KeyCode::KeyR,
        "space" => KeyCode::Space,
        "shift" => KeyCode::ShiftLeft,
        "ctrl" => KeyCode::ControlLeft,
        "tab" => KeyCode::Tab,
        "f12" => KeyCode::F12,
        "escape" | "esc" => KeyCode::Escape,
        _ => return None,
    })
}

/// The unit motion of a movement key.
fn movement(code: KeyCode) -> Option<MoveInput> {
    let m = |forward, right, up| {
        Some(MoveInput {
            forward,
            right,
            up,
            fast: false,
        })
    };
    match code {
        KeyCode::KeyW => m(1.0, 0.0, 0.0),
        KeyCode::KeyS => m(-1.0, 0.0, 0.0),
        KeyCode::KeyD => m(0.0, 1.0, 0.0),
        KeyCode::KeyA => m(0.0, -1.0, 0.0),
        KeyCode::KeyE | KeyCode::Space => m(0.0, 0.0, 1.0),
        KeyCode::KeyQ | KeyCode::ControlLeft => m(0.0, 0.0, -1.0),
        _ => None,
    }
}

fn parents(nodes: &[oabvh::layout::Node]) -> Vec<u32> {
    let mut p = vec![0u32; nodes.len()];
    for (i, n) in nodes.iter().enumerate() {
        if !n.is_leaf() {
            p[n.first as usize] = i as u32;
            p[n.first as usize + 1] = i as u32;
        }
    }
    p
}

impl App {
    fn new(opts: ViewerOptions, script: Vec<Step>) -> Self {
        let settings = Settings {
            mode: Mode::Normals,
            brute: false,
            brute_triangles: 1000,
            metric: Default::default(),
            climb_out: false,
            push_to_origin: false,
            hull: opts.hull,
            builder: opts.builder,
            root: 0,
            boxes_depth: None,
            resolution: 1.0,
            path: opts
                .mesh
                .as_ref()
                .map(|p| p.display().to_string())
                .unwrap_or_default(),
        };
        let source = match &opts.mesh {
            Some(p) => Source::File(p.clone()),
            None => Source::Mesh(Arc::new(Mesh::embedded()), "embedded teapot".into()),
        };
        let job = Job::start(source, opts.builder, opts.hull);
        Self {
            opts,
            script: script.into(),
            gfx: None,
            fatal: None,
            active: None,
            job: Some(job),
            error: None,
            cam: FlyCamera::look_at(oabvh::glam::Vec3::Z, oabvh::glam::Vec3::ZERO, 1.0),
            keys: HashMap::new(),
            released: Vec::new(),
            last_advance: Instant::now(),
            holds: Vec::new(),
            mouse: Mouse::default(),
            settings,
            figures: Figures::default(),
            last_frame: Instant::now(),
            frames: 0,
            timed: (0, 0.0, 0.0),
            wait_frames: 0,
            screenshot: None,
            shots: 0,
            show_panel: true,
            window_size: (0, 0),
            logged: None,
            fallback: false,
        }
    }

    fn init_gfx(&mut self, el: &ActiveEventLoop) -> Result<Gfx, String> {
        let (w, h) = self.opts.size;
        let attrs = Window::default_attributes()
            .with_title("oabvh")
            .with_inner_size(LogicalSize::new(w as f64, h as f64));
        let window = Arc::new(
            el.create_window(attrs)
                .map_err(|e| format!("cannot open a window: {e}"))?,
        );
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let surface = instance
            .create_surface(window.clone())
            .map_err(|e| {
                format!("no GPU adapter can draw into the window ({e}); `oabvh render` makes the same images on the CPU")
            })?;
        let gpu = Gpu::with_instance(&instance, Some(&surface)).map_err(|e| {
            format!("{e}. The viewer needs a GPU adapter; `oabvh render` makes the same images on the CPU")
        })?;
        let size = window.inner_size();
        let mut config = surface
            .get_default_config(&gpu.adapter, size.width.max(1), size.height.max(1))
            .ok_or("the window's surface does not work with this adapter")?;
        let caps = surface.get_capabilities(&gpu.adapter);
        // A plain (non-sRGB) format shows the shade pass's bytes as they are.
        if let Some(f) = caps.formats.iter().find(|f| !f.is_srgb()) {
            config.format = *f;
        }
        config.present_mode = wgpu::PresentMode::AutoNoVsync;
        surface.configure(&gpu.device, &config);
        let presenter = Presenter::new(&gpu, config.format);
        let egui_ctx = egui::Context::default();
        let egui_state = egui_winit::State::new(
            egui_ctx.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(gpu.limits.max_texture_dimension_2d as usize),
        );
        let egui_renderer =
            egui_wgpu::Renderer::new(&gpu.device, config.format, Default::default());
        self.figures.device = gpu.describe();
        // Software adapters trace at half resolution by default to stay interactive.
        if gpu.info.device_type == wgpu::DeviceType::Cpu {
            self.settings.resolution = 0.5;
        }
        if let Some(r) = self.opts.resolution {
            self.settings.resolution = r.clamp(0.05, 1.0);
        }
        Ok(Gfx {
            window,
            instance,
            surface,
            config,
            gpu,
            presenter,
            egui_ctx,
            egui_state,
            egui_renderer,
        })
    }

    /// Installs a finished job's scene (uploading it), or shows its error.
    fn finish_job(&mut self, result: Result<Loaded, String>) {
        let Some(gfx) = &self.gfx else { return };
        let loaded = match result {
            Ok(l) => l,
            Err(e) => {
                self.error = Some(e);
                // Back to what is shown, so a failed rebuild is not retried every frame.
                if let Some(a) = &self.active {
                    self.settings.hull = a.scene.bvh.hull_kind();
                    self.settings.builder = a.builder;
                }
                self.ensure_some_scene();
                return;
            }
        };
        let same_mesh = self
            .active
            .as_ref()
            .is_some_and(|a| Arc::ptr_eq(&a.mesh, &loaded.mesh));
        let scene = Scene::new(&loaded.mesh, loaded.bvh);
        let upload = GpuScene::upload(&gfx.gpu, &scene, &loaded.name)
            .and_then(|g| Tracer::new(&gfx.gpu, &g).map(|t| (g, t)));
        match upload {
            Ok((gscene, tracer)) => {
                let stats = scene.bvh.stats();
                let parents = parents(&scene.bvh.nodes);
                if !same_mesh {
                    self.cam = FlyCamera::framing(&scene.bvh.bounds);
                    self.settings.brute_triangles = self
                        .settings
                        .brute_triangles
                        .min(stats.triangles as u32)
                        .max(1);
                }
                self.settings.root = 0;
                self.settings.hull = loaded.hull;
                self.settings.builder = loaded.builder;
                if !std::mem::take(&mut self.fallback) {
                    self.error = None;
                }
                self.active = Some(Active {
                    scene,
                    mesh: loaded.mesh,
                    name: loaded.name,
                    gscene,
                    tracer,
                    build_ms: loaded.build_ms,
                    builder: loaded.builder,
                    stats,
                    parents,
                });
            }
            Err(e) => {
                self.error = Some(e.to_string());
                if let Some(a) = &self.active {
                    self.settings.hull = a.scene.bvh.hull_kind();
                    self.settings.builder = a.builder;
                }
            }
        }
        self.ensure_some_scene();
    }

    /// Without any scene (the first file failed), falls back to the embedded mesh.
    fn ensure_some_scene(&mut self) {
        if self.active.is_none() && self.job.is_none() {
            self.fallback = true;
            self.job = Some(Job::start(
                Source::Mesh(Arc::new(Mesh::embedded()), "embedded teapot".into()),
                self.settings.builder,
                self.settings.hull,
            ));
        }
    }

    fn open(&mut self, path: &Path) {
        if self.job.is_some() {
            self.error = Some(format!(
                "{}: wait for the current job to finish",
                path.display()
            ));
            return;
        }
        self.settings.path = path.display().to_string();
        self.job = Some(Job::start(
            Source::File(path.to_path_buf()),
            self.settings.builder,
            self.settings.hull,
        ));
    }

    /// Rebuilds when the panel changed hull or builder.
    fn rebuild_if_changed(&mut self) {
        let Some(a) = &self.active else { return };
        let current = (a.scene.bvh.hull_kind(), a.builder);
        if self.job.is_none() && (self.settings.hull, self.settings.builder) != current {
            self.job = Some(Job::start(
                Source::Mesh(a.mesh.clone(), a.name.clone()),
                self.settings.builder,
                self.settings.hull,
            ));
        }
    }

    fn handle_key(&mut self, el: &ActiveEventLoop, code: KeyCode, pressed: bool) {
        let now = Instant::now();
        if pressed {
            if self.keys.contains_key(&code) {
                return; // auto-repeat
            }
            self.keys.insert(code, now);
            match code {
                KeyCode::KeyF => {
                    if let Some(a) = &self.active {
                        let b = a.scene.subtree_bounds(self.settings.root);
                        let speed = self.cam.speed;
                        self.cam = FlyCamera::framing(&b);
                        self.cam.speed = speed;
                    }
                }
                KeyCode::KeyR => self.cam.reset(),
                KeyCode::F12 => self.screenshot = Some(self.next_shot_path()),
                KeyCode::Tab => self.show_panel = !self.show_panel,
                KeyCode::Escape => el.exit(),
                _ => {}
            }
        } else if let Some(t) = self.keys.remove(&code) {
            if movement(code).is_some() {
                let held = now.duration_since(t.max(self.last_advance));
                self.released.push((code, held.as_secs_f32()));
            }
        }
    }

    fn next_shot_path(&mut self) -> PathBuf {
        self.shots += 1;
        match &self.opts.screenshot {
            Some(p) if self.opts.frames.is_none() => p.clone(),
            _ => PathBuf::from(format!("oabvh-screenshot-{}.png", self.shots)),
        }
    }

    /// Moves the camera for the time since it last moved: keys held throughout move it
    /// together, keys pressed or released in between for the time they were down.
    fn advance_camera(&mut self, now: Instant) {
        let since = std::mem::replace(&mut self.last_advance, now);
        let fast = self.keys.contains_key(&KeyCode::ShiftLeft)
            || self.keys.contains_key(&KeyCode::ShiftRight);
        let mut whole = MoveInput {
            fast,
            ..Default::default()
        };
        let mut parts = std::mem::take(&mut self.released);
        for (&code, &t) in &self.keys {
            let Some(m) = movement(code) else { continue };
            if t <= since {
                whole.forward += m.forward;
                whole.right += m.right;
                whole.up += m.up;
            } else {
                parts.push((code, now.duration_since(t).as_secs_f32()));
            }
        }
        whole.forward = whole.forward.clamp(-1.0, 1.0);
        whole.right = whole.right.clamp(-1.0, 1.0);
        whole.up = whole.up.clamp(-1.0, 1.0);
        self.cam
            .advance(&whole, now.duration_since(since).as_secs_f32());
        for (code, secs) in parts {
            if let Some(m) = movement(code) {
                self.cam.advance(&MoveInput { fast, ..m }, secs);
            }
        }
    }

    /// Runs script steps until one has to wait.
    fn run_script(&mut self, el: &ActiveEventLoop) {
        let now = Instant::now();
        let due: Vec<KeyCode> = self
            .holds
            .iter()
            .filter(|(_, t)| *t <= now)
            .map(|(k, _)| *k)
            .collect();
        for k in due {
            self.handle_key(el, k, false);
        }
        self.holds.retain(|(_, t)| *t > now);
        if self.wait_frames > 0 {
            self.wait_frames -= 1;
            return;
        }
        while let Some(step) = self.script.pop_front() {
            match step {
                Step::Frames(n) => {
                    self.wait_frames = n;
                    return;
                }
                Step::Wait => {
                    if self.job.is_some() || !self.holds.is_empty() || self.active.is_none() {
                        self.script.push_front(Step::Wait);
                        return;
                    }
                }
                Step::Key(name, secs) => match key_code(&name) {
                    Some(k) => {
                        self.handle_key(el, k, true);
                        self.holds.push((k, now + Duration::from_secs_f32(secs)));
                    }
                    None => self.error = Some(format!("script: unknown key '{name}'")),
                },
                Step::Press(name) => match key_code(&name) {
                    Some(k) => {
                        self.handle_key(el, k, true);
                        self.handle_key(el, k, false);
                    }
                    None => self.error = Some(format!("script: unknown key '{name}'")),
                },
                Step::Drop(p) | Step::Open(p) => self.open(&p),
                Step::Set(k, v) => {
                    let r = match k.as_str() {
                        "mode" => v.parse::<Mode>().map(|m| {
                            self.settings.brute = m == Mode::Brute;
                            if m != Mode::Brute {
                                self.settings.mode = m;
                            }
                        }),
                        "hull" => v
                            .parse::<HullKind>()
                            .map(|h| self.settings.hull = h)
                            .map_err(|e| e.to_string()),
                        "builder" => v
                            .parse::<Builder>()
                            .map(|b| self.settings.builder = b)
                            .map_err(|e| e.to_string()),
                        "camera" => match (&self.active, v.as_str()) {
                            (Some(a), "primary" | "inside") => {
                                let b = &a.scene.bvh.bounds;
                                let c = if v == "inside" {
                                    oabvh::rays::Camera::inside(b)
                                } else {
                                    oabvh::rays::Camera::primary(b)
                                };
                                self.cam = FlyCamera::look_at(c.eye, c.target, self.cam.speed);
                                Ok(())
                            }
                            _ => Err(format!(
                                "script: camera '{v}' needs a mesh and primary or inside"
                            )),
                        },
                        _ => Err(format!("script: unknown setting '{k}'")),
                    };
                    if let Err(e) = r {
                        self.error = Some(e);
                    }
                }
                Step::Screenshot(p) => {
                    self.screenshot = Some(p);
                    return;
                }
                Step::Quit => {
                    el.exit();
                    return;
                }
            }
        }
    }

    /// One frame, as an outline: pending input and script steps, the camera, then (unless
    /// the window is minimised) the traced frame and the panel on screen, and the panel's
    /// requests, the error log and the end of a timed run.
    fn redraw(&mut self, el: &ActiveEventLoop) {
        let (now, dt) = self.tick();
        self.take_finished_job();
        self.run_script(el);
        self.advance_camera(now);
        // The window's part is lent out while the frame is drawn, so that the phases take
        // it beside the app's other fields; none of them reads `self.gfx`.
        let Some(mut gfx) = self.gfx.take() else {
            return;
        };
        let req = self.render(&mut gfx, dt);
        self.gfx = Some(gfx);
        let Some(req) = req else { return }; // minimised
        self.count_frame(dt);
        self.apply_requests(el, &req);
        self.rebuild_if_changed();
        self.log_new_error();
        self.stop_after_frames(el);
    }

    /// The frame's clock: returns now and the seconds since the last frame began.
    fn tick(&mut self) -> (Instant, f32) {
        let now = Instant::now();
        let dt = (now - self.last_frame).as_secs_f32();
        self.last_frame = now;
        (now, dt)
    }

    /// Installs the job's result once it has finished; no job runs after that (unless
    /// the result starts the fallback).
    fn take_finished_job(&mut self) {
        if let Some(r) = self.job.as_ref().and_then(|j| j.poll()) {
            self.job = None;
            self.finish_job(r);
        }
    }

    /// The GPU's part of a frame: traces the scene, lays out the panel, draws both into
    /// the window (and a screenshot, when one is due) and presents. Returns the panel's
    /// requests, or None, having drawn nothing, while the window is minimised.
    fn render(&mut self, gfx: &mut Gfx, dt: f32) -> Option<ui::Requests> {
        let size = self.frame_size(gfx)?;
        let traced = self.trace(gfx, size.traced);
        self.smooth_frame_ms(dt);
        let panel = self.run_panel(gfx);
        let frame = self.acquire_frame(gfx);
        let shot = self.screenshot.take();
        let readback = self.present(gfx, size, traced.as_ref(), &panel, frame, shot.is_some());
        if let (Some(path), Some(readback)) = (shot, readback) {
            self.save_screenshot(gfx, size.window, readback, &path);
        }
        Some(panel.req)
    }

    /// The window's size (recorded for the timing line, even when minimised) and the
    /// traced size (the panel's resolution of it, at least 1×1); None while the window
    /// is minimised.
    fn frame_size(&mut self, gfx: &Gfx) -> Option<FrameSize> {
        let (ww, wh) = (gfx.config.width, gfx.config.height);
        self.window_size = (ww, wh);
        let size = gfx.window.inner_size();
        if size.width == 0 || size.height == 0 {
            return None;
        }
        let tw = ((ww as f32 * self.settings.resolution) as u32).max(1);
        let th = ((wh as f32 * self.settings.resolution) as u32).max(1);
        Some(FrameSize {
            window: (ww, wh),
            traced: (tw, th),
        })
    }

    /// Trace the frame on the GPU: with a scene, traces it at `(tw, th)` and waits for
    /// the totals, which give the trace's figures and this frame's colour scale. Returns
    /// what the shade pass needs, or None without a scene or when the trace failed (the
    /// error shown). With a scene, the scene's figures are its own, trace or not.
    fn trace(&mut self, gfx: &Gfx, (tw, th): (u32, u32)) -> Option<Traced> {
        let a = self.active.as_mut()?;
        let opts = render_options(&self.settings, &self.cam, a, tw, th);
        let t = Instant::now();
        let mut enc = gfx.gpu.device.create_command_encoder(&Default::default());
        let r = a.tracer.encode_trace(&gfx.gpu, &a.gscene, &opts, &mut enc);
        let traced = match r.and_then(|_| {
            gfx.gpu.queue.submit([enc.finish()]);
            a.tracer.read_totals(&gfx.gpu)
        }) {
            Ok(tot) => {
                let params = trace_figures(&mut self.figures, &tot, t.elapsed(), (tw, th), &opts);
                if tot.overflowed > 0 {
                    self.error = Some(format!(
                        "{} rays overflowed the GPU traversal stack",
                        tot.overflowed
                    ));
                }
                Some((opts, params))
            }
            Err(e) => {
                self.error = Some(e.to_string());
                None
            }
        };
        scene_figures(&mut self.figures, a, opts.trace.root);
        traced
    }

    /// The panel's frame time: the first frame's, then a running average (nine tenths
    /// the old, a tenth the new).
    fn smooth_frame_ms(&mut self, dt: f32) {
        let ms = dt as f64 * 1e3;
        self.figures.frame_ms = if self.figures.frame_ms == 0.0 {
            ms
        } else {
            0.9 * self.figures.frame_ms + 0.1 * ms
        };
    }

    /// Draw the panel: runs egui on the window's input (laying out the panel only while
    /// it is shown), hands egui's platform output to the window, and tessellates.
    fn run_panel(&mut self, gfx: &mut Gfx) -> Panel {
        let raw = gfx.egui_state.take_egui_input(&gfx.window);
        let busy = self.job.as_ref().map(|j| (j.what.clone(), j.progress()));
        let mut req = ui::Requests::default();
        let show = self.show_panel;
        let full = gfx.egui_ctx.run_ui(raw, |ui| {
            if show {
                req = ui::panel(
                    ui,
                    &mut self.settings,
                    &self.figures,
                    busy.as_ref().map(|(w, p)| (w.as_str(), *p)),
                    self.error.as_deref(),
                );
            }
        });
        gfx.egui_state
            .handle_platform_output(&gfx.window, full.platform_output);
        let pixels_per_point = full.pixels_per_point;
        let jobs = gfx.egui_ctx.tessellate(full.shapes, pixels_per_point);
        Panel {
            jobs,
            textures: full.textures_delta,
            pixels_per_point,
            req,
        }
    }

    /// The window's texture to draw this frame into, or None: on a timeout or an occluded
    /// window, after reconfiguring an outdated surface, or after replacing a lost one (a
    /// failure to replace it shown as the error).
    fn acquire_frame(&mut self, gfx: &mut Gfx) -> Option<wgpu::SurfaceTexture> {
        match gfx.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => Some(t),
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => None,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Validation => {
                gfx.reconfigure();
                None
            }
            wgpu::CurrentSurfaceTexture::Lost => {
                match gfx.instance.create_surface(gfx.window.clone()) {
                    Ok(s) => {
                        gfx.surface = s;
                        gfx.surface.configure(&gfx.gpu.device, &gfx.config);
                    }
                    Err(e) => self.error = Some(format!("the window's surface was lost: {e}")),
                }
                None
            }
        }
    }

    /// Present: uploads the panel's new textures; draws the shaded frame (when traced)
    /// and the panel into the window's `frame` (when there is one) and, with `shot`, into
    /// a texture of its own that is copied out; submits, presents `frame` and frees the
    /// panel's old textures. Returns the screenshot's read-back, when `shot`.
    fn present(
        &self,
        gfx: &mut Gfx,
        size: FrameSize,
        traced: Option<&Traced>,
        panel: &Panel,
        frame: Option<wgpu::SurfaceTexture>,
        shot: bool,
    ) -> Option<Readback> {
        gfx.update_panel_textures(&panel.textures);
        let sd = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [size.window.0, size.window.1],
            pixels_per_point: panel.pixels_per_point,
        };
        let targets = gfx.targets(frame.as_ref(), shot, size.window);
        let mut enc = gfx.gpu.device.create_command_encoder(&Default::default());
        if let (Some(a), Some((opts, params))) = (&self.active, traced) {
            a.tracer
                .encode_shade(&gfx.gpu, &a.gscene, opts, params, &mut enc);
        }
        let extra = gfx.egui_renderer.update_buffers(
            &gfx.gpu.device,
            &gfx.gpu.queue,
            &mut enc,
            &panel.jobs,
            &sd,
        );
        let pixels = match (&self.active, traced) {
            (Some(a), Some(_)) => a.tracer.pixels(),
            _ => None,
        };
        for (view, _) in &targets {
            gfx.encode_pass(&mut enc, view, pixels, size, &panel.jobs, &sd);
        }
        let readback = match targets.last() {
            Some((_, Some(tex))) => Some(gfx.encode_readback(&mut enc, tex, size.window)),
            _ => None,
        };
        gfx.gpu
            .queue
            .submit(extra.into_iter().chain([enc.finish()]));
        if let Some(f) = frame {
            gfx.window.pre_present_notify();
            gfx.gpu.queue.present(f);
        }
        for id in &panel.textures.free {
            gfx.egui_renderer.free_texture(id);
        }
        readback
    }

    /// Screenshot: waits for the read-back and writes it to `path` as a PNG, saying so
    /// and clearing the error, or showing why not.
    fn save_screenshot(
        &mut self,
        gfx: &Gfx,
        (ww, wh): (u32, u32),
        (buf, bpr): Readback,
        path: &Path,
    ) {
        let bgra = matches!(
            gfx.config.format,
            wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb
        );
        match save_readback(&gfx.gpu, &buf, bpr, ww, wh, bgra, path) {
            Ok(()) => {
                println!("screenshot {}", path.display());
                self.error = None;
            }
            Err(e) => self.error = Some(e),
        }
    }

    /// Counts a frame drawn with a scene; from the third on, frames drawn while no job
    /// runs are timed (their seconds and trace milliseconds summed).
    fn count_frame(&mut self, dt: f32) {
        if self.active.is_some() {
            self.frames += 1;
            if self.frames > 2 && self.job.is_none() {
                self.timed.0 += 1;
                self.timed.1 += dt as f64;
                self.timed.2 += self.figures.trace_ms;
            }
        }
    }

    /// The panel's requests, which take effect from the next frame: open the path,
    /// frame the traced root (as the F key does), reset the camera, take a screenshot,
    /// walk the traced root up or down the hierarchy.
    fn apply_requests(&mut self, el: &ActiveEventLoop, req: &ui::Requests) {
        if req.open {
            let p = PathBuf::from(self.settings.path.trim());
            self.open(&p);
        }
        if req.frame {
            self.handle_key(el, KeyCode::KeyF, true);
            self.handle_key(el, KeyCode::KeyF, false);
        }
        if req.reset {
            self.cam.reset();
        }
        if req.screenshot {
            self.screenshot = Some(self.next_shot_path());
        }
        self.walk_root(req);
    }

    /// Moves the traced root to its parent, or to its first or second child when it has
    /// children (the child's request winning).
    fn walk_root(&mut self, req: &ui::Requests) {
        if let Some(a) = &self.active {
            let root = self.settings.root as usize;
            let n = a.scene.bvh.nodes[root];
            if req.parent {
                self.settings.root = a.parents[root];
            }
            if !n.is_leaf() && (req.child0 || req.child1) {
                self.settings.root = n.first + req.child1 as u32;
            }
        }
    }

    /// Writes each new error to stderr, once.
    fn log_new_error(&mut self) {
        if self.error != self.logged {
            if let Some(e) = &self.error {
                eprintln!("oabvh view: {e}");
            }
            self.logged = self.error.clone();
        }
    }

    /// With `--frames n`: once n frames are drawn, no job runs and the script is done,
    /// exits; with `--screenshot`, after one more frame, which writes it.
    fn stop_after_frames(&mut self, el: &ActiveEventLoop) {
        if let Some(n) = self.opts.frames {
            if self.frames >= n && self.job.is_none() && self.script.is_empty() {
                if let Some(p) = self.opts.screenshot.clone() {
                    if self.frames == n {
                        // One more frame that writes the screenshot.
                        self.screenshot = Some(p);
                        return;
                    }
                }
                el.exit();
            }
        }
    }
}

/// The window's size and the size traced, in pixels.
#[derive(Clone, Copy)]
struct FrameSize {
    window: (u32, u32),
    traced: (u32, u32),
}

/// What a frame's trace hands the shade pass: its options and the shading parameters.
type Traced = (RenderOptions, ShadeParams);

/// A screenshot's read-back buffer and its bytes per row (padded to 256).
type Readback = (wgpu::Buffer, u32);

/// A frame's panel, tessellated for the GPU, and what its user asked for.
struct Panel {
    jobs: Vec<egui::ClippedPrimitive>,
    textures: egui::TexturesDelta,
    pixels_per_point: f32,
    req: ui::Requests,
}

impl Gfx {
    /// Uploads the panel's new and changed textures.
    fn update_panel_textures(&mut self, textures: &egui::TexturesDelta) {
        for (id, deltas) in &textures.set {
            for delta in deltas {
                self.egui_renderer
                    .update_texture(&self.gpu.device, &self.gpu.queue, *id, delta);
            }
        }
    }

    /// The views a frame is drawn into: the window's `frame` (when there is one), then,
    /// with `shot`, a texture of the window's size and format that can be copied out
    /// (kept beside its view).
    fn targets(
        &self,
        frame: Option<&wgpu::SurfaceTexture>,
        shot: bool,
        (ww, wh): (u32, u32),
    ) -> Vec<(wgpu::TextureView, Option<wgpu::Texture>)> {
        let mut targets = Vec::new();
        if let Some(f) = frame {
            targets.push((f.texture.create_view(&Default::default()), None));
        }
        if shot {
            let tex = self.gpu.device.create_texture(&wgpu::TextureDescriptor {
                label: Some("screenshot"),
                size: wgpu::Extent3d {
                    width: ww,
                    height: wh,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: self.config.format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
                view_formats: &[],
            });
            targets.push((tex.create_view(&Default::default()), Some(tex)));
        }
        targets
    }

    /// Encodes one pass into `view`: clears it, draws the shaded `pixels` (traced at
    /// `size.traced`) over the window when there are any, then the panel.
    fn encode_pass(
        &self,
        enc: &mut wgpu::CommandEncoder,
        view: &wgpu::TextureView,
        pixels: Option<&wgpu::Buffer>,
        size: FrameSize,
        jobs: &[egui::ClippedPrimitive],
        sd: &egui_wgpu::ScreenDescriptor,
    ) {
        let mut pass = enc
            .begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("frame"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: 0.01,
                            g: 0.01,
                            b: 0.012,
                            a: 1.0,
                        }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            })
            .forget_lifetime();
        if let Some(px) = pixels {
            self.presenter
                .draw(&self.gpu, &mut pass, px, size.traced, size.window);
        }
        self.egui_renderer.render(&mut pass, jobs, sd);
    }

    /// Copies the screenshot texture `tex` (the window's size) into a new buffer that can
    /// be mapped, rows padded to 256 bytes; returns the buffer and its bytes per row.
    fn encode_readback(
        &self,
        enc: &mut wgpu::CommandEncoder,
        tex: &wgpu::Texture,
        (ww, wh): (u32, u32),
    ) -> Readback {
        let bpr = (ww * 4).div_ceil(256) * 256;
        let buf = self.gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("screenshot read-back"),
            size: bpr as u64 * wh as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        enc.copy_texture_to_buffer(
            tex.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buf,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(bpr),
                    rows_per_image: Some(wh),
                },
            },
            tex.size(),
        );
        (buf, bpr)
    }
}

/// A trace's figures from its `tot`als (it took `took` at `tw`×`th`), and the shade
/// pass's parameters for `opts`, scaled to the totals' heat maximum.
fn trace_figures(
    f: &mut Figures,
    tot: &FrameTotals,
    took: Duration,
    (tw, th): (u32, u32),
    opts: &RenderOptions,
) -> ShadeParams {
    f.trace_ms = took.as_secs_f64() * 1e3;
    f.rays = (tw * th) as u64;
    f.node_tests_per_ray = tot.node_tests as f64 / f.rays as f64;
    f.tri_tests_per_ray = tot.tri_tests as f64 / f.rays as f64;
    f.scale_max = tot.heat_max(opts.mode, opts.metric);
    f.traced = (tw, th);
    ShadeParams {
        mode: opts.mode,
        metric: opts.metric,
        climb_out: opts.climb_out,
        single_depth: opts.depth.is_some(),
        scale_max: f.scale_max,
    }
}

/// The figures of the scene shown, the traced root's depth that of node `root`.
fn scene_figures(f: &mut Figures, a: &Active, root: u32) {
    f.name = a.name.clone();
    f.triangles = a.stats.triangles;
    f.nodes = a.stats.nodes;
    f.depth = a.stats.depth;
    f.build_ms = a.build_ms;
    f.sah_cost = a.stats.sah_cost;
    f.root_depth = a.scene.depths[root as usize];
}

/// What the panel's settings ask the tracer for, at `w`×`h`.
fn render_options(s: &Settings, cam: &FlyCamera, a: &Active, w: u32, h: u32) -> RenderOptions {
    let mode = if s.brute { Mode::Brute } else { s.mode };
    let mut o = RenderOptions::new(&a.scene, w, h, mode);
    o.camera = cam.camera();
    o.metric = s.metric;
    o.climb_out = s.climb_out;
    o.depth = s.boxes_depth;
    o.brute_triangles = s.brute_triangles.clamp(1, a.stats.triangles as u32);
    o.trace.root = s.root.min(a.stats.nodes as u32 - 1);
    o.trace.push_to_origin = s.push_to_origin;
    o
}

fn save_readback(
    gpu: &Gpu,
    buf: &wgpu::Buffer,
    bpr: u32,
    w: u32,
    h: u32,
    bgra: bool,
    path: &Path,
) -> Result<(), String> {
    let (tx, rx) = std::sync::mpsc::channel();
    buf.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = tx.send(r);
    });
    gpu.device
        .poll(wgpu::PollType::Wait {
            submission_index: None,
            timeout: None,
        })
        .map_err(|e| format!("screenshot: {e}"))?;
    rx.recv()
        .map_err(|_| "screenshot: read-back never completed".to_string())?
        .map_err(|e| format!("screenshot: {e}"))?;
    let data = buf
        .get_mapped_range(..)
        .map_err(|e| format!("screenshot: {e}"))?;
    let mut img = oabvh_render::RgbaImage::new(w, h);
    for y in 0..h {
        let row = &data[(y * bpr) as usize..(y * bpr + w * 4) as usize];
        for x in 0..w {
            let p = &row[(x * 4) as usize..(x * 4 + 4) as usize];
            let c = if bgra {
                [p[2], p[1], p[0], 255]
            } else {
                [p[0], p[1], p[2], 255]
            };
            img.put_pixel(x, y, oabvh_render::image::Rgba(c));
        }
    }
    drop(data);
    buf.unmap();
    oabvh_render::save_png(&img, path).map_err(|e| e.to_string())
}

impl ApplicationHandler for App {
    fn resumed(&mut self, el: &ActiveEventLoop) {
        if self.gfx.is_some() {
            return;
        }
        match self.init_gfx(el) {
            Ok(g) => self.gfx = Some(g),
            Err(e) => {
                self.fatal = Some(e);
                el.exit();
            }
        }
    }

    fn window_event(&mut self, el: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(gfx) = self.gfx.as_mut() else { return };
        let consumed = gfx.egui_state.on_window_event(&gfx.window, &event).consumed;
        let over_panel = gfx.egui_ctx.is_pointer_over_egui();
        match event {
            WindowEvent::CloseRequested => el.exit(),
            WindowEvent::Resized(_) | WindowEvent::ScaleFactorChanged { .. } => gfx.reconfigure(),
            WindowEvent::DroppedFile(path) => self.open(&path),
            WindowEvent::KeyboardInput { event, .. } => {
                if let PhysicalKey::Code(code) = event.physical_key {
                    let pressed = event.state == ElementState::Pressed;
                    // Releases always count, so a key never sticks.
                    if !consumed || !pressed {
                        self.handle_key(el, code, pressed);
                    }
                }
            }
            WindowEvent::MouseInput { state, button, .. } => {
                let down = state == ElementState::Pressed;
                if down && over_panel {
                    return;
                }
                match button {
                    MouseButton::Left => self.mouse.look = down,
                    MouseButton::Middle | MouseButton::Right => self.mouse.pan = down,
                    _ => {}
                }
            }
            WindowEvent::CursorMoved { position, .. } => {
                if let Some((x, y)) = self.mouse.last {
                    let (dx, dy) = ((position.x - x) as f32, (position.y - y) as f32);
                    if self.mouse.look {
                        self.cam.look(dx, dy);
                    } else if self.mouse.pan {
                        self.cam.pan(dx, dy);
                    }
                }
                self.mouse.last = Some((position.x, position.y));
            }
            WindowEvent::MouseWheel { delta, .. } if !over_panel => {
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 50.0,
                };
                self.cam.wheel(steps);
            }
            WindowEvent::RedrawRequested => self.redraw(el),
            _ => {}
        }
    }

    fn about_to_wait(&mut self, _el: &ActiveEventLoop) {
        if let Some(g) = &self.gfx {
            g.window.request_redraw();
        }
    }
}
