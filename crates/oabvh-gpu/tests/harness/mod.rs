//! A test harness (libtest-mimic, for `harness = false` test targets) for tests that need
//! what only run time can tell: a GPU adapter, the shared meshes, a program. Each need is
//! probed once, and only where a test that the command line selects has it. A test whose
//! need is missing is reported as ignored with the reason — unless the need's
//! `OABVH_REQUIRE_*` variable is `1`, when it runs and fails. `--ignored` and
//! `--include-ignored` run such tests as they would `#[ignore]` ones; `--list`, name
//! filters, `--exact` and `--skip` behave as with the built-in harness.

use libtest_mimic::{Arguments, Completion, Trial};
use std::process::ExitCode;
use std::sync::OnceLock;

/// Something some tests need.
pub struct Need {
    /// What it is: a test that lacks it is ignored as "needs {what}".
    what: &'static str,
    /// The variable that, set to `1`, makes the tests run (and fail) without it.
    require: &'static str,
    /// Ok where it is there, else why not.
    probe: fn() -> Result<(), String>,
    /// The probe's answer, once asked.
    answer: OnceLock<Result<(), String>>,
}

impl Need {
    pub const fn new(
        what: &'static str,
        require: &'static str,
        probe: fn() -> Result<(), String>,
    ) -> Self {
        Need {
            what,
            require,
            probe,
            answer: OnceLock::new(),
        }
    }

    /// Why a test that needs this is ignored; None where it is there or required.
    fn missing(&self) -> Option<String> {
        if std::env::var(self.require).as_deref() == Ok("1") {
            return None;
        }
        let answer = self.answer.get_or_init(|| {
            let a = (self.probe)();
            if let Err(why) = &a {
                eprintln!(
                    "note: tests that need {} are ignored ({}=1 runs them): {why}",
                    self.what, self.require
                );
            }
            a
        });
        answer.is_err().then(|| format!("needs {}", self.what))
    }
}

/// A GPU adapter that `oabvh_gpu::Gpu::new` opens.
pub static GPU: Need = Need::new("a GPU adapter", "OABVH_REQUIRE_GPU", || {
    oabvh_gpu::Gpu::new().map(drop).map_err(|e| e.to_string())
});

/// A test: its name, what it needs, and its body, which passes by returning and fails
/// by panicking.
pub struct Test {
    pub name: &'static str,
    pub needs: Vec<&'static Need>,
    pub body: fn(),
}

/// Runs the selected tests as the command line says and returns the exit status.
pub fn run(tests: Vec<Test>) -> ExitCode {
    let args = Arguments::from_args();
    // `--list` without `--ignored` says nothing of which tests are ignored: no probe.
    let probing = !args.list || args.ignored;
    let trials = tests
        .into_iter()
        .map(|t| {
            let selected =
                !args.is_filtered_out(&Trial::test(t.name, || Ok(())).with_ignored_flag(true));
            let missing: Vec<String> = if selected && probing {
                t.needs.iter().filter_map(|n| n.missing()).collect()
            } else {
                Vec::new()
            };
            let body = t.body;
            let test = move || {
                body();
                Ok(())
            };
            if missing.is_empty() {
                Trial::test(t.name, test)
            } else if args.ignored || args.include_ignored {
                // Flagged, so that `--ignored` selects it; both flags run it.
                Trial::test(t.name, test).with_ignored_flag(true)
            } else {
                // A flagged test is reported without a reason; one that ignores itself as
                // it runs is reported with it.
                let reason = missing.join("; ");
                Trial::ignorable_test(t.name, move || Ok(Completion::ignored_with(reason)))
            }
        })
        .collect();
    libtest_mimic::run(&args, trials).exit_code()
}

/// `trial!(body, NEED, …)`: the [`Test`] named as its body function is.
macro_rules! trial {
    ($body:ident $(, $need:expr)* $(,)?) => {
        $crate::harness::Test {
            name: stringify!($body),
            needs: vec![$(&$need),*],
            body: $body,
        }
    };
}
pub(crate) use trial;
