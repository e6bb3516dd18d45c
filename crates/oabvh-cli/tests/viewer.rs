//! The viewer in a real window under Xvfb, and `render --gpu`, on whatever GPU adapter
//! there is (lavapipe in CI). Without an adapter, Xvfb or (where a test presses keys)
//! xdotool, the tests that need them are reported as ignored — unless
//! `OABVH_REQUIRE_GPU=1`, when they run and fail.

#[path = "../../oabvh-gpu/tests/harness/mod.rs"]
mod harness;

use harness::{trial, Need, GPU};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, Output, Stdio};
use std::time::{Duration, Instant};

static XVFB: Need = Need::new("Xvfb", "OABVH_REQUIRE_GPU", || program("Xvfb", "-version"));

static XDOTOOL: Need = Need::new("xdotool", "OABVH_REQUIRE_GPU", || {
    program("xdotool", "version")
});

/// Ok where `name` runs.
fn program(name: &str, arg: &str) -> Result<(), String> {
    Command::new(name)
        .arg(arg)
        .output()
        .map(drop)
        .map_err(|e| format!("{name}: {e}"))
}

fn main() -> ExitCode {
    harness::run(vec![
        trial!(starts_on_the_embedded_mesh_and_on_a_file, XVFB, GPU),
        trial!(
            scripted_keys_move_the_camera_and_a_bad_drop_is_survived,
            XVFB,
            GPU
        ),
        trial!(real_keys_resizing_and_scaling, XVFB, XDOTOOL, GPU),
        trial!(no_display_is_a_clear_error),
        trial!(no_adapter_is_a_clear_error, XVFB),
        trial!(no_arguments_without_a_display_is_the_viewers_error),
        trial!(no_arguments_opens_the_viewer, XVFB, XDOTOOL, GPU),
        trial!(a_bad_first_file_falls_back_to_the_teapot, XVFB, GPU),
        trial!(render_gpu_matches_cpu, GPU),
    ])
}

/// A private X server for one test, killed when dropped.
struct Xvfb {
    child: Child,
    display: String,
    _turn: std::sync::MutexGuard<'static, ()>,
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        // SIGTERM lets the server remove its lock and socket for the next test.
        let _ = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status();
        let t = Instant::now();
        while t.elapsed() < Duration::from_secs(3) {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// One viewer at a time: each renders on the same two CPU cores through lavapipe, and
/// six at once make frames seconds long.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn xvfb() -> Xvfb {
    let turn = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    // -displayfd lets the server pick a free display and tell us which.
    let mut child = match Command::new("Xvfb")
        .args([
            "-displayfd",
            "1",
            "-screen",
            "0",
            "1600x1000x24",
            "-nolisten",
            "tcp",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
    {
        Ok(c) => c,
        Err(e) => panic!("Xvfb not available ({e})"),
    };
    use std::io::BufRead;
    let mut line = String::new();
    let out = child.stdout.take().unwrap();
    std::io::BufReader::new(out).read_line(&mut line).unwrap();
    let n = line.trim();
    assert!(!n.is_empty(), "Xvfb gave no display");
    // Wait until the server accepts connections on its socket.
    let socket = format!("/tmp/.X11-unix/X{n}");
    let t = Instant::now();
    while std::os::unix::net::UnixStream::connect(&socket).is_err() {
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "Xvfb :{n} never listened"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    Xvfb {
        child,
        display: format!(":{n}"),
        _turn: turn,
    }
}

fn teapot() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../oabvh/assets/teapot.obj")
}

fn bunny_small() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../oabvh/assets/bunny-small.obj")
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("oabvh-viewer-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn viewer(x: &Xvfb, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_oabvh"));
    c.arg("view")
        .args(args)
        .env("DISPLAY", &x.display)
        .env_remove("WAYLAND_DISPLAY");
    c
}

/// Runs the viewer to completion (at most a minute), which must succeed. A refused X
/// connection (the test's server, not the viewer) is retried once.
fn run(x: &Xvfb, args: &[&str]) -> Output {
    let out = run_once(x, args);
    if String::from_utf8_lossy(&out.stderr).contains("Failed to open connection to X server") {
        std::thread::sleep(Duration::from_secs(1));
        return checked(run_once(x, args));
    }
    checked(out)
}

fn checked(out: Output) -> Output {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "viewer failed: {err}");
    out
}

fn run_once(x: &Xvfb, args: &[&str]) -> Output {
    let mut child = viewer(x, args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("viewer {args:?} ran over a minute");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    child.wait_with_output().unwrap()
}

fn png(path: &Path) -> image::RgbaImage {
    image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgba8()
}

/// The CPU renderer's image of what the viewer shows first (SPEC.md `primary` camera of
/// the mesh, the viewer's aspect), at the traced size.
fn cpu_view(mesh: &Path, w: u32, h: u32) -> image::RgbaImage {
    let out = tmp(&format!(
        "cpu-{w}x{h}-{}.png",
        mesh.file_stem().unwrap().to_string_lossy()
    ));
    let o = Command::new(env!("CARGO_BIN_EXE_oabvh"))
        .args([
            "render",
            mesh.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ])
        .args(["--width", &w.to_string(), "--height", &h.to_string()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    png(&out)
}

/// Share of pixels right of the panel (x ≥ 45 % of the width) where the screenshot,
/// traced at half resolution, shows the CPU image's colour.
fn matches_cpu(shot: &image::RgbaImage, cpu: &image::RgbaImage) -> f64 {
    let (w, h) = cpu.dimensions();
    let (mut same, mut all) = (0, 0);
    for y in 0..h {
        for x in (w * 45 / 100)..w {
            all += 1;
            let a = shot.get_pixel(2 * x + 1, 2 * y + 1).0;
            let b = cpu.get_pixel(x, y).0;
            if (0..3).all(|k| a[k].abs_diff(b[k]) <= 2) {
                same += 1;
            }
        }
    }
    same as f64 / all as f64
}

fn mesh_pixels(img: &image::RgbaImage) -> usize {
    let bg = [24u8, 24, 28];
    img.pixels()
        .filter(|p| {
            (0..3).any(|k| p.0[k].abs_diff(bg[k]) > 8)
                && p.0[..3].iter().map(|&c| c as u32).sum::<u32>() > 200
        })
        .count()
}

fn starts_on_the_embedded_mesh_and_on_a_file() {
    let x = xvfb();
    for (mesh, args) in [
        (teapot(), vec![]),
        (bunny_small(), vec![bunny_small().display().to_string()]),
    ] {
        let shot = tmp(&format!("start-{}.png", args.len()));
        let mut a: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        let s = shot.display().to_string();
        a.extend(["--frames", "4", "--screenshot", &s, "--resolution", "0.5"]);
        let out = run(&x, &a);
        assert!(String::from_utf8_lossy(&out.stdout).contains("screenshot"));
        let img = png(&shot);
        assert_eq!(img.dimensions(), (1280, 720));
        let cpu = cpu_view(&mesh, 640, 360);
        let m = matches_cpu(&img, &cpu);
        assert!(
            m > 0.97,
            "{}: only {:.1} % like the CPU image",
            mesh.display(),
            m * 100.0
        );
        assert!(
            mesh_pixels(&img) > 20_000,
            "{}: mesh too small",
            mesh.display()
        );
    }
}

fn scripted_keys_move_the_camera_and_a_bad_drop_is_survived() {
    let x = xvfb();
    let (a, b, c) = (tmp("key-a.png"), tmp("key-b.png"), tmp("drop.png"));
    let bad = tmp("bad.obj");
    std::fs::write(&bad, "v 0 0 0\nv 1 0 0\nf 1 2 9\n").unwrap();
    let script = tmp("script.txt");
    std::fs::write(
        &script,
        format!(
            "wait\nframes 2\nscreenshot {}\nkey w 0.4\nkey d 0.2\nframes 2\nwait\nscreenshot {}\n\
             press r\ndrop {}\nframes 2\nwait\nframes 2\nscreenshot {}\nquit\n",
            a.display(),
            b.display(),
            bad.display(),
            c.display()
        ),
    )
    .unwrap();
    let s = script.display().to_string();
    run(&x, &["--script", &s, "--resolution", "0.5"]);
    let (ia, ib, ic) = (png(&a), png(&b), png(&c));
    let differ = ia.pixels().zip(ib.pixels()).filter(|(p, q)| p != q).count();
    assert!(differ > 20_000, "moving changed only {differ} pixels");
    // After the reset and the failed drop, the teapot is still shown as at the start,
    // and the panel shows the error in red.
    let cpu = cpu_view(&teapot(), 640, 360);
    assert!(
        matches_cpu(&ic, &cpu) > 0.97,
        "the teapot is gone after a bad drop"
    );
    let red = ic
        .pixels()
        .filter(|p| p.0[0] > 200 && p.0[1] > 80 && p.0[1] < 140 && p.0[2] < 140)
        .count();
    assert!(red > 50, "no error text in the panel ({red} red pixels)");
}

/// Real X key events (xdotool), a resize and high-DPI scaling.
fn real_keys_resizing_and_scaling() {
    let x = xvfb();
    let (a, b) = (tmp("x-a.png"), tmp("x-b.png"));
    let script = tmp("x-script.txt");
    std::fs::write(
        &script,
        format!(
            "wait\nframes 2\nscreenshot {}\nframes 100000000\n",
            a.display()
        ),
    )
    .unwrap();
    let mut child = viewer(
        &x,
        &[
            "--script",
            script.to_str().unwrap(),
            "--screenshot",
            b.to_str().unwrap(),
            "--resolution",
            "0.5",
        ],
    )
    .env("WINIT_X11_SCALE_FACTOR", "1.5")
    .stdout(Stdio::null())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    let start = Instant::now();
    while !a.exists() {
        if let Some(st) = child.try_wait().unwrap() {
            let mut err = String::new();
            use std::io::Read;
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut err)
                .unwrap();
            panic!("viewer exited ({st}): {err}");
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no first screenshot"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let xdo = |args: &[&str]| {
        let o = Command::new("xdotool")
            .args(args)
            .env("DISPLAY", &x.display)
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        if !e.trim().is_empty() {
            eprintln!("xdotool {args:?}: {e}");
        }
        String::from_utf8_lossy(&o.stdout).trim().to_string()
    };
    let wid = xdo(&["search", "--name", "^oabvh$"]);
    let wid = wid.lines().next().expect("the viewer's window").to_string();
    xdo(&["windowfocus", "--sync", &wid]);
    // Let the viewer see the focus change before the key arrives.
    std::thread::sleep(Duration::from_millis(300));
    // Held for seconds: events reach the viewer between frames, and a loaded machine
    // may take over a second per frame on lavapipe.
    xdo(&["keydown", "w"]);
    std::thread::sleep(Duration::from_millis(4000));
    xdo(&["keyup", "w"]);
    std::thread::sleep(Duration::from_millis(300));
    xdo(&["key", "F12"]);
    let wait_for = |p: &Path| {
        let t = Instant::now();
        while !p.exists() {
            assert!(
                t.elapsed() < Duration::from_secs(30),
                "{} never written",
                p.display()
            );
            std::thread::sleep(Duration::from_millis(50));
        }
        std::thread::sleep(Duration::from_millis(300));
    };
    wait_for(&b);
    let (ia, ib) = (png(&a), png(&b));
    // The window is 1280×720 logical pixels at scale 1.5.
    assert_eq!(ia.dimensions(), (1920, 1080));
    let differ = ia.pixels().zip(ib.pixels()).filter(|(p, q)| p != q).count();
    assert!(differ > 20_000, "W changed only {differ} pixels");
    // Resize, then screenshot again: the new size, still drawn.
    std::fs::remove_file(&b).unwrap();
    xdo(&["windowsize", &wid, "700", "400"]);
    std::thread::sleep(Duration::from_millis(800));
    xdo(&["key", "F12"]);
    wait_for(&b);
    let ir = png(&b);
    assert_eq!(ir.dimensions(), (700, 400));
    assert!(mesh_pixels(&ir) > 2_000);
    // Minimising (unmapping) and restoring must not end it.
    xdo(&["windowunmap", "--sync", &wid]);
    std::thread::sleep(Duration::from_millis(500));
    xdo(&["windowmap", "--sync", &wid]);
    std::thread::sleep(Duration::from_millis(500));
    assert!(
        child.try_wait().unwrap().is_none(),
        "the viewer died when unmapped"
    );
    xdo(&["windowfocus", "--sync", &wid]);
    xdo(&["key", "Escape"]);
    let t = Instant::now();
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            assert!(st.success(), "exit status {st}");
            break;
        }
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "Escape did not close it"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn no_display_is_a_clear_error() {
    let out = Command::new(env!("CARGO_BIN_EXE_oabvh"))
        .args(["view", "--frames", "1"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("oabvh render"), "{err}");
}

fn no_adapter_is_a_clear_error() {
    let x = xvfb();
    let out = viewer(&x, &["--frames", "1"])
        .env("WGPU_BACKEND", "dx12") // not compiled in on Linux: no adapter
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no GPU adapter") && err.contains("oabvh render"),
        "{err}"
    );
}

/// With no arguments `oabvh` is the viewer: without a display the viewer's error.
fn no_arguments_without_a_display_is_the_viewers_error() {
    let out = Command::new(env!("CARGO_BIN_EXE_oabvh"))
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot open a window"));
}

/// With no arguments `oabvh` is the viewer: under Xvfb a window named "oabvh" that Esc
/// closes.
fn no_arguments_opens_the_viewer() {
    let x = xvfb();
    let spawn = || {
        Command::new(env!("CARGO_BIN_EXE_oabvh"))
            .env("DISPLAY", &x.display)
            .env_remove("WAYLAND_DISPLAY")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let mut child = spawn();
    let mut retried = false;
    let xdo = |args: &[&str]| {
        let o = Command::new("xdotool")
            .args(args)
            .env("DISPLAY", &x.display)
            .output()
            .unwrap();
        String::from_utf8_lossy(&o.stdout).trim().to_string()
    };
    let start = Instant::now();
    let wid = loop {
        if let Some(st) = child.try_wait().unwrap() {
            let mut err = String::new();
            use std::io::Read;
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut err)
                .unwrap();
            if err.contains("Failed to open connection to X server") && !retried {
                retried = true;
                std::thread::sleep(Duration::from_secs(1));
                child = spawn();
                continue;
            }
            panic!("oabvh exited ({st}): {err}");
        }
        let w = xdo(&["search", "--name", "^oabvh$"]);
        if let Some(w) = w.lines().next() {
            break w.to_string();
        }
        assert!(start.elapsed() < Duration::from_secs(60), "no window");
        std::thread::sleep(Duration::from_millis(100));
    };
    std::thread::sleep(Duration::from_millis(1500));
    xdo(&["windowfocus", "--sync", &wid]);
    std::thread::sleep(Duration::from_millis(300));
    xdo(&["key", "Escape"]);
    let t = Instant::now();
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            assert!(st.success(), "exit status {st}");
            break;
        }
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "Esc did not close it"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// A bad file on the command line: the error on stderr and in the panel, the embedded
/// teapot shown instead.
fn a_bad_first_file_falls_back_to_the_teapot() {
    let x = xvfb();
    let bad = tmp("first-bad.obj");
    std::fs::write(&bad, "v 0 0 0\nf 1 2 3\n").unwrap();
    let shot = tmp("first-bad.png");
    let (b, s) = (bad.display().to_string(), shot.display().to_string());
    let out = run(
        &x,
        &[
            &b,
            "--frames",
            "3",
            "--screenshot",
            &s,
            "--resolution",
            "0.5",
        ],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("first-bad.obj:2:"), "{err}");
    let img = png(&shot);
    assert!(matches_cpu(&img, &cpu_view(&teapot(), 640, 360)) > 0.97);
    let red = img
        .pixels()
        .filter(|p| p.0[0] > 200 && p.0[1] > 80 && p.0[1] < 140 && p.0[2] < 140)
        .count();
    assert!(red > 50, "no error text in the panel");
}

/// `render --gpu` gives the CPU's image (normals mode: ≥ 99.9 % of pixels identical).
fn render_gpu_matches_cpu() {
    let (c, g) = (tmp("cpu.png"), tmp("gpu.png"));
    let (cs, gs) = (c.display().to_string(), g.display().to_string());
    let render = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_oabvh"))
            .arg("render")
            .args(args)
            .args(["--width", "128", "--height", "128"])
            .output()
            .unwrap()
    };
    let out = render(&["-o", &cs]);
    assert!(out.status.success());
    let out = render(&["--gpu", "-o", &gs]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("on gpu"));
    let (a, b) = (png(&c), png(&g));
    let same = a.pixels().zip(b.pixels()).filter(|(x, y)| x == y).count();
    assert!(
        same as f64 >= 0.999 * (128.0 * 128.0),
        "{same} of 16384 pixels agree"
    );
}
