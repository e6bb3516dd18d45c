//! Scripted input for automation and tests: events injected into the same handlers
//! that real key presses, drops and the panel use.
//!
//! One command per line (`#` starts a comment):
//! ```text
//! frames 3            # let three frames pass
//! wait                # until no load or build is running
//! key w 0.5           # hold W for half a second (any key name the viewer knows)
//! press f             # press and release a key
//! drop mesh.obj       # as if the file were dropped on the window
//! open mesh.obj       # as if typed into the panel's path field
//! set mode cost       # mode normals|cost|boxes|brute, hull obb|aabb, builder ploc|sah|reference,
//!                     # camera primary|inside (the standard views of the mesh)
//! screenshot out.png  # write the current frame
//! quit
//! ```

use std::path::PathBuf;

/// One scripted step.
#[derive(Clone, Debug, PartialEq)]
pub enum Step {
    /// Let frames pass.
    Frames(u32),
    /// Wait until no background job runs.
    Wait,
    /// Hold a key for some seconds.
    Key(String, f32),
    /// Press and release a key.
    Press(String),
    /// Drop a file on the window.
    Drop(PathBuf),
    /// Open a file from the panel.
    Open(PathBuf),
    /// Change a panel setting.
    Set(String, String),
    /// Write a screenshot.
    Screenshot(PathBuf),
    /// Close the viewer.
    Quit,
}

/// Parses a script; errors name the file and line.
pub fn parse(file: &str, text: &str) -> Result<Vec<Step>, String> {
    let mut steps = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let err = |m: &str| format!("{file}:{}: {m}: '{line}'", i + 1);
        let mut w = line.split_whitespace();
        let cmd = w.next().unwrap_or("");
        let args: Vec<&str> = w.collect();
        let step = match (cmd, args.as_slice()) {
            ("frames", [n]) => Step::Frames(n.parse().map_err(|_| err("expected a count"))?),
            ("wait", []) => Step::Wait,
            ("key", [k, s]) => {
                let secs: f32 = s.parse().map_err(|_| err("expected seconds"))?;
                if !(0.0..=60.0).contains(&secs) {
                    return Err(err("seconds must be within 0..60"));
                }
                Step::Key(k.to_string(), secs)
            }
            ("press", [k]) => Step::Press(k.to_string()),
            ("drop", [p]) => Step::Drop(PathBuf::from(p)),
            ("open", [p]) => Step::Open(PathBuf::from(p)),
            ("set", [k, v]) => Step::Set(k.to_string(), v.to_string()),
            ("screenshot", [p]) => Step::Screenshot(PathBuf::from(p)),
            ("quit", []) => Step::Quit,
            _ => return Err(err("unknown command or wrong arguments")),
        };
        steps.push(step);
    }
    Ok(steps)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_names_bad_lines() {
        let s = parse(
            "s",
            "# hi\nframes 2\nkey w 0.5 # hold\nset mode cost\nquit\n",
        )
        .unwrap();
        assert_eq!(
            s,
            vec![
                Step::Frames(2),
                Step::Key("w".into(), 0.5),
                Step::Set("mode".into(), "cost".into()),
                Step::Quit
            ]
        );
        let e = parse("s.txt", "frames 1\nfly away\n").unwrap_err();
        assert!(e.starts_with("s.txt:2:"), "{e}");
        assert!(parse("s", "key w 100").is_err());
        assert!(parse("s", "frames x").is_err());
    }
}
