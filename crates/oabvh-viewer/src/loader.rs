//! Loading and building off the window's thread, with progress the panel can show.

use oabvh::{build, BuildOptions, Builder, Bvh, HullKind, Mesh};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::mpsc::{channel, Receiver, TryRecvError};
use std::sync::Arc;
use std::time::Instant;

/// Where a job's mesh comes from.
#[derive(Clone)]
pub enum Source {
    /// A file to load.
    File(PathBuf),
    /// A mesh already in memory (the embedded one, or the current one to rebuild).
    Mesh(Arc<Mesh>, String),
}

/// What a finished job hands back.
pub struct Loaded {
    /// The mesh.
    pub mesh: Arc<Mesh>,
    /// Its name (file path or "embedded teapot").
    pub name: String,
    /// The hierarchy built over it.
    pub bvh: Bvh,
    /// Build time in milliseconds.
    pub build_ms: f64,
    /// How it was built.
    pub builder: Builder,
    /// Its hulls.
    pub hull: HullKind,
}

/// A background load-and-build.
pub struct Job {
    /// What is being done, for the panel.
    pub what: String,
    progress: Arc<AtomicU32>,
    rx: Receiver<Result<Loaded, String>>,
}

impl Job {
    /// Starts loading (if a file) and building on a new thread.
    pub fn start(source: Source, builder: Builder, hull: HullKind) -> Self {
        let what = match &source {
            Source::File(p) => format!("loading {}", p.display()),
            Source::Mesh(_, n) => format!("building {builder}+{hull} for {n}"),
        };
        let progress = Arc::new(AtomicU32::new(0));
        let (tx, rx) = channel();
        let p = progress.clone();
        std::thread::spawn(move || {
            let run = || -> Result<Loaded, String> {
                let (mesh, name) = match source {
                    Source::File(path) => (
                        Arc::new(Mesh::load(&path).map_err(|e| e.to_string())?),
                        path.display().to_string(),
                    ),
                    Source::Mesh(m, n) => (m, n),
                };
                if builder == Builder::Reference {
                    let limit = BuildOptions::new(builder, hull).reference.max_triangles;
                    if mesh.triangles.len() > limit {
                        return Err(format!(
                            "{name}: the reference builder is limited to {limit} triangles ({} here); use ploc or sah",
                            mesh.triangles.len()
                        ));
                    }
                }
                let opts =
                    BuildOptions::new(builder, hull).with_progress(Arc::new(move |f: f32| {
                        p.store((f.clamp(0.0, 1.0) * 1e6) as u32, Ordering::Relaxed)
                    }));
                let t = Instant::now();
                let bvh = build(&mesh, &opts).map_err(|e| format!("{name}: {e}"))?;
                Ok(Loaded {
                    mesh,
                    name,
                    bvh,
                    build_ms: t.elapsed().as_secs_f64() * 1e3,
                    builder,
                    hull,
                })
            };
            // The receiver may be gone (the viewer closed): nothing to do then.
            let _ = tx.send(run());
        });
        Self { what, progress, rx }
    }

    /// Fraction of the build done.
    pub fn progress(&self) -> f32 {
        self.progress.load(Ordering::Relaxed) as f32 / 1e6
    }

    /// The result, once there is one.
    pub fn poll(&self) -> Option<Result<Loaded, String>> {
        match self.rx.try_recv() {
            Ok(r) => Some(r),
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => Some(Err(format!("{}: the job stopped", self.what))),
        }
    }
}
