//! Compute pipelines: trace (one record per pixel) and shade (records to RGBA8).

use crate::context::{Gpu, GpuError};
use crate::layout::GpuScene;
use oabvh::glam::Vec3;
use oabvh::HullKind;
use oabvh_render::{
    colormap_lut, CostMetric, Frame, Mode, PixelRecord, RenderOptions, RgbaImage, Scene,
    ShadeParams,
};
use std::time::Instant;

const TRACE_WGSL: &str = include_str!("shaders/trace.wgsl");
const SHADE_WGSL: &str = include_str!("shaders/shade.wgsl");
/// Set in a record's `face` by a ray whose traversal stack would have overflowed.
const OVERFLOW: u32 = 1 << 31;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct TraceParams {
    eye: [f32; 3],
    width: u32,
    forward: [f32; 3],
    height: u32,
    right: [f32; 3],
    mode: u32,
    up: [f32; 3],
    root: u32,
    scene_center: [f32; 3],
    push_to_origin: u32,
    scene_half: [f32; 3],
    depth: u32,
    tan_half_fov: f32,
    aspect: f32,
    brute_count: u32,
    _pad: u32,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ShadeUniform {
    forward: [f32; 3],
    width: u32,
    right: [f32; 3],
    height: u32,
    up: [f32; 3],
    mode: u32,
    tan_half_fov: f32,
    aspect: f32,
    metric: u32,
    climb_out: u32,
    single_depth: u32,
    scale_max: u32,
    _pad: [u32; 2],
}

/// The camera basis exactly as `Camera::ray` computes it.
fn basis(opts: &RenderOptions) -> (Vec3, Vec3, Vec3, f32, f32) {
    let c = &opts.camera;
    let fwd = (c.target - c.eye).normalize_or(Vec3::NEG_Z);
    let right = fwd.cross(c.up).normalize_or(Vec3::X);
    let up = right.cross(fwd);
    let tan = (c.vfov_degrees.to_radians() * 0.5).tan();
    (fwd, right, up, tan, opts.width as f32 / opts.height as f32)
}

fn storage(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn uniform(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn pipeline(
    gpu: &Gpu,
    label: &str,
    source: &str,
    layout: &wgpu::BindGroupLayout,
    constants: &[(&str, f64)],
) -> wgpu::ComputePipeline {
    let module = gpu
        .device
        .create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(label),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
    let pl = gpu
        .device
        .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(label),
            bind_group_layouts: &[Some(layout)],
            immediate_size: 0,
        });
    gpu.device
        .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(label),
            layout: Some(&pl),
            module: &module,
            entry_point: Some("main"),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants,
                zero_initialize_workgroup_memory: false,
            },
            cache: None,
        })
}

/// Frame totals the trace pass sums on the GPU (read with [`Tracer::read_totals`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FrameTotals {
    /// Ray–hull tests of all pixels.
    pub node_tests: u64,
    /// Ray–triangle tests of all pixels.
    pub tri_tests: u64,
    /// Largest node + triangle tests of a pixel.
    pub max_all: u32,
    /// Largest node tests of a pixel.
    pub max_nodes: u32,
    /// Largest triangle tests of a pixel.
    pub max_tris: u32,
    /// Largest number of hulls a pixel's ray passed through (boxes mode).
    pub max_hulls: u32,
    /// Rays whose traversal stack would have overflowed.
    pub overflowed: u32,
    /// Rays that hit something.
    pub hits: u32,
}

impl FrameTotals {
    /// The top of the colour scale that [`ShadeParams::for_frame`] would pick.
    pub fn heat_max(&self, mode: Mode, metric: CostMetric) -> u32 {
        let m = match (mode, metric) {
            (Mode::Boxes, _) => self.max_hulls,
            (_, CostMetric::All) => self.max_all,
            (_, CostMetric::Nodes) => self.max_nodes,
            (_, CostMetric::Triangles) => self.max_tris,
        };
        m.max(1)
    }
}

/// Pipelines for one scene (the trace shader is specialised to its hull kind and stack
/// size) and the output buffers of the last image size.
pub struct Tracer {
    trace_layout: wgpu::BindGroupLayout,
    trace: wgpu::ComputePipeline,
    shade_layout: wgpu::BindGroupLayout,
    shade: wgpu::ComputePipeline,
    lut: wgpu::Buffer,
    trace_params: wgpu::Buffer,
    shade_params: wgpu::Buffer,
    totals: wgpu::Buffer,
    size: (u32, u32),
    records: Option<wgpu::Buffer>,
    pixels: Option<wgpu::Buffer>,
}

impl Tracer {
    /// Compiles the pipelines for `scene`.
    pub fn new(gpu: &Gpu, scene: &GpuScene) -> Result<Self, GpuError> {
        let src = TRACE_WGSL.replace("{{STACK_SIZE}}", &scene.stack_size.to_string());
        let obb = if scene.hull == HullKind::Obb {
            1.0
        } else {
            0.0
        };
        gpu.checked("compiling the shaders", || {
            let dev = &gpu.device;
            let trace_layout = dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("trace"),
                entries: &[
                    uniform(0),
                    storage(1, true),
                    storage(2, true),
                    storage(3, true),
                    storage(4, true),
                    storage(5, false),
                    storage(6, false),
                ],
            });
            let shade_layout = dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("shade"),
                entries: &[
                    uniform(0),
                    storage(1, true),
                    storage(2, true),
                    storage(3, true),
                    storage(4, false),
                ],
            });
            let trace = pipeline(gpu, "trace", &src, &trace_layout, &[("HULL_OBB", obb)]);
            let shade = pipeline(gpu, "shade", SHADE_WGSL, &shade_layout, &[]);
            use wgpu::util::DeviceExt;
            let lut_words: Vec<u32> = colormap_lut()
                .iter()
                .map(|c| u32::from_le_bytes(*c))
                .collect();
            let lut = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("colour map"),
                contents: bytemuck::cast_slice(&lut_words),
                usage: wgpu::BufferUsages::STORAGE,
            });
            let ubuf = |label: &str, size: usize| {
                dev.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(label),
                    size: size as u64,
                    usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                })
            };
            Self {
                trace_layout,
                trace,
                shade_layout,
                shade,
                lut,
                trace_params: ubuf("trace params", std::mem::size_of::<TraceParams>()),
                shade_params: ubuf("shade params", std::mem::size_of::<ShadeUniform>()),
                totals: dev.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("totals"),
                    size: 40,
                    usage: wgpu::BufferUsages::STORAGE
                        | wgpu::BufferUsages::COPY_SRC
                        | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }),
                size: (0, 0),
                records: None,
                pixels: None,
            }
        })
    }

    fn ensure_size(&mut self, gpu: &Gpu, w: u32, h: u32) -> Result<(), GpuError> {
        if self.size == (w, h) && self.records.is_some() {
            return Ok(());
        }
        let n = w as u64 * h as u64;
        let rec_bytes = n * std::mem::size_of::<PixelRecord>() as u64;
        let limit = gpu.storage_limit();
        if rec_bytes > limit {
            return Err(GpuError::TooLarge(format!(
                "a {w}x{h} image needs {rec_bytes} bytes of pixel records, more than the {limit} bytes one storage buffer may hold"
            )));
        }
        let dev = &gpu.device;
        self.records = Some(dev.create_buffer(&wgpu::BufferDescriptor {
            label: Some("records"),
            size: rec_bytes,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        }));
        self.pixels = Some(dev.create_buffer(&wgpu::BufferDescriptor {
            label: Some("pixels"),
            size: n * 4,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        }));
        self.size = (w, h);
        Ok(())
    }

    /// The buffer of packed RGBA8 pixels the shade pass writes (for a viewer to copy).
    pub fn pixels(&self) -> Option<&wgpu::Buffer> {
        self.pixels.as_ref()
    }

    /// Records the trace pass for `opts` into `enc`.
    pub fn encode_trace(
        &mut self,
        gpu: &Gpu,
        scene: &GpuScene,
        opts: &RenderOptions,
        enc: &mut wgpu::CommandEncoder,
    ) -> Result<(), GpuError> {
        self.ensure_size(gpu, opts.width, opts.height)?;
        let (fwd, right, up, tan, aspect) = basis(opts);
        let p = TraceParams {
            eye: opts.camera.eye.to_array(),
            width: opts.width,
            forward: fwd.to_array(),
            height: opts.height,
            right: right.to_array(),
            mode: match opts.mode {
                Mode::Normals | Mode::Cost => 0,
                Mode::Boxes => 1,
                Mode::Brute => 2,
            },
            up: up.to_array(),
            root: opts.trace.root,
            scene_center: scene.bounds.center().to_array(),
            push_to_origin: opts.trace.push_to_origin as u32,
            scene_half: (scene.bounds.extent() * 0.5).to_array(),
            depth: opts.depth.unwrap_or(u32::MAX),
            tan_half_fov: tan,
            aspect,
            brute_count: opts.brute_triangles,
            _pad: 0,
        };
        gpu.queue
            .write_buffer(&self.trace_params, 0, bytemuck::bytes_of(&p));
        let bind = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("trace"),
            layout: &self.trace_layout,
            entries: &[
                entry(0, &self.trace_params),
                entry(1, &scene.nodes),
                entry(2, &scene.tris),
                entry(3, &scene.prims),
                entry(4, &scene.mesh_tris),
                entry(5, self.records.as_ref().expect("sized")),
                entry(6, &self.totals),
            ],
        });
        enc.clear_buffer(&self.totals, 0, None);
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("trace"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&self.trace);
        pass.set_bind_group(0, &bind, &[]);
        pass.dispatch_workgroups(opts.width.div_ceil(8), opts.height.div_ceil(8), 1);
        Ok(())
    }

    /// Records the shade pass (records of the last trace to packed pixels) into `enc`.
    pub fn encode_shade(
        &self,
        gpu: &Gpu,
        scene: &GpuScene,
        opts: &RenderOptions,
        params: &ShadeParams,
        enc: &mut wgpu::CommandEncoder,
    ) {
        let (fwd, right, up, tan, aspect) = basis(opts);
        let u = ShadeUniform {
            forward: fwd.to_array(),
            width: opts.width,
            right: right.to_array(),
            height: opts.height,
            up: up.to_array(),
            mode: match params.mode {
                Mode::Normals => 0,
                Mode::Cost => 1,
                Mode::Boxes => 2,
                Mode::Brute => 3,
            },
            tan_half_fov: tan,
            aspect,
            metric: match params.metric {
                CostMetric::All => 0,
                CostMetric::Nodes => 1,
                CostMetric::Triangles => 2,
            },
            climb_out: params.climb_out as u32,
            single_depth: params.single_depth as u32,
            scale_max: params.scale_max,
            _pad: [0; 2],
        };
        gpu.queue
            .write_buffer(&self.shade_params, 0, bytemuck::bytes_of(&u));
        let bind = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shade"),
            layout: &self.shade_layout,
            entries: &[
                entry(0, &self.shade_params),
                entry(1, self.records.as_ref().expect("traced")),
                entry(2, &scene.mesh_tris),
                entry(3, &self.lut),
                entry(4, self.pixels.as_ref().expect("traced")),
            ],
        });
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("shade"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&self.shade);
        pass.set_bind_group(0, &bind, &[]);
        pass.dispatch_workgroups(opts.width.div_ceil(8), opts.height.div_ceil(8), 1);
    }

    /// Reads the totals of the last trace submitted (waits for it).
    pub fn read_totals(&self, gpu: &Gpu) -> Result<FrameTotals, GpuError> {
        let b = read_back(gpu, &self.totals)?;
        let w: Vec<u32> = bytemuck::pod_collect_to_vec(&b);
        Ok(FrameTotals {
            node_tests: w[0] as u64 | (w[1] as u64) << 32,
            tri_tests: w[2] as u64 | (w[3] as u64) << 32,
            max_all: w[4],
            max_nodes: w[5],
            max_tris: w[6],
            max_hulls: w[7],
            overflowed: w[8],
            hits: w[9],
        })
    }

    /// Traces `opts` and reads the records back; the frame's time is the trace alone
    /// (submit to completion), not the read-back.
    pub fn render(
        &mut self,
        gpu: &Gpu,
        gscene: &GpuScene,
        scene: &Scene,
        opts: &RenderOptions,
    ) -> Result<Frame, GpuError> {
        opts.check(scene).map_err(|e| GpuError::Runtime(e.0))?;
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        gpu.checked("tracing", || self.encode_trace(gpu, gscene, opts, &mut enc))??;
        let start = Instant::now();
        gpu.queue.submit([enc.finish()]);
        wait(gpu)?;
        let elapsed = start.elapsed();
        let bytes = read_back(gpu, self.records.as_ref().expect("traced"))?;
        let records: Vec<PixelRecord> = bytemuck::pod_collect_to_vec(&bytes);
        let overflowed = match opts.mode {
            Mode::Brute => 0,
            _ => records.iter().filter(|r| r.face & OVERFLOW != 0).count(),
        };
        if overflowed > 0 {
            return Err(GpuError::TooLarge(format!(
                "the hierarchy is deeper than the GPU traversal stack ({} entries): {overflowed} pixels overflowed it",
                gscene.stack_size
            )));
        }
        Ok(Frame::from_records(
            opts.width,
            opts.height,
            records,
            elapsed,
        ))
    }

    /// Shades the records of the last [`Tracer::render`] on the GPU and reads the image
    /// back (no legend: that is drawn on the CPU).
    pub fn shade(
        &self,
        gpu: &Gpu,
        gscene: &GpuScene,
        opts: &RenderOptions,
        params: &ShadeParams,
    ) -> Result<RgbaImage, GpuError> {
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        gpu.checked("shading", || {
            self.encode_shade(gpu, gscene, opts, params, &mut enc)
        })?;
        gpu.queue.submit([enc.finish()]);
        wait(gpu)?;
        let bytes = read_back(gpu, self.pixels.as_ref().expect("traced"))?;
        RgbaImage::from_raw(opts.width, opts.height, bytes)
            .ok_or_else(|| GpuError::Runtime("pixel buffer of the wrong size".into()))
    }
}

fn entry(binding: u32, buffer: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry {
        binding,
        resource: buffer.as_entire_binding(),
    }
}

fn wait(gpu: &Gpu) -> Result<(), GpuError> {
    gpu.device
        .poll(wgpu::PollType::Wait {
            submission_index: None,
            timeout: None,
        })
        .map(|_| ())
        .map_err(|e| GpuError::Runtime(format!("waiting for the GPU: {e}")))
}

fn read_back(gpu: &Gpu, src: &wgpu::Buffer) -> Result<Vec<u8>, GpuError> {
    let size = src.size();
    let staging = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("read back"),
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut enc = gpu.device.create_command_encoder(&Default::default());
    enc.copy_buffer_to_buffer(src, 0, &staging, 0, size);
    gpu.queue.submit([enc.finish()]);
    let (tx, rx) = std::sync::mpsc::channel();
    staging.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = tx.send(r);
    });
    wait(gpu)?;
    rx.recv()
        .map_err(|_| GpuError::Runtime("read-back never completed".into()))?
        .map_err(|e| GpuError::Runtime(format!("mapping the read-back buffer: {e}")))?;
    let view = staging
        .get_mapped_range(..)
        .map_err(|e| GpuError::Runtime(format!("reading back: {e}")))?;
    let out = view.to_vec();
    drop(view);
    staging.unmap();
    Ok(out)
}

/// Traces one image on the GPU (compiling the pipelines for it) and reads back its
/// records, to be shaded by [`oabvh_render::shade`] like a CPU frame.
pub fn render_gpu(
    gpu: &Gpu,
    gscene: &GpuScene,
    scene: &Scene,
    opts: &RenderOptions,
) -> Result<Frame, GpuError> {
    Tracer::new(gpu, gscene)?.render(gpu, gscene, scene, opts)
}

/// Traces and shades one image on the GPU, returning the GPU's own pixels (no legend) and
/// the frame.
pub fn shade_gpu(
    gpu: &Gpu,
    gscene: &GpuScene,
    scene: &Scene,
    opts: &RenderOptions,
) -> Result<(RgbaImage, Frame), GpuError> {
    let mut t = Tracer::new(gpu, gscene)?;
    let frame = t.render(gpu, gscene, scene, opts)?;
    let params = ShadeParams::for_frame(opts, &frame);
    Ok((t.shade(gpu, gscene, opts, &params)?, frame))
}
