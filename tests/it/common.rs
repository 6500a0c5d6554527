//! Helpers every test module shares: the binary under test and the prologue of
//! a CLI test (run, check the status, parse the JSON; a generated box, sliced),
//! a relative comparison with its tolerance as an argument, an absolute one,
//! the line of a parse error, a triangle's normal, a seeded random number
//! generator, Cura's definitions directory, PrusaSlicer's command line, and
//! (in [`data`]) where the test inputs are.

pub mod data;

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `morphwatt` binary cargo built for these tests.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_morphwatt"))
}

/// Cura's definitions directory (the folder with `fdmprinter.def.json`,
/// which CuraEngine needs and its Debian package lacks):
/// `$MORPHWATT_CURA_DEFS` (tests/run sets it), the `cura` package's
/// `/usr/share/cura/resources/definitions`, or tests/run's unpacked copy in
/// `~/.cache/morphwatt`. Panics with how to get it when none has it.
#[track_caller]
pub fn cura_defs() -> PathBuf {
    let mut c: Vec<PathBuf> = Vec::new();
    if let Some(d) = std::env::var_os("MORPHWATT_CURA_DEFS") {
        c.push(d.into());
    }
    c.push("/usr/share/cura/resources/definitions".into());
    if let Some(h) = std::env::var_os("HOME") {
        c.push(Path::new(&h).join(".cache/morphwatt/cura/usr/share/cura/resources/definitions"));
    }
    c.into_iter()
        .find(|d| d.join("fdmprinter.def.json").is_file())
        .unwrap_or_else(|| {
            panic!(
                "Cura's fdmprinter.def.json not found: set MORPHWATT_CURA_DEFS to the definitions \
                 folder of the `cura` package (tests/run does: apt-get download cura; dpkg-deb -x)"
            )
        })
}

/// Running a command the way the CLI tests do: every failure names the
/// command line, its exit status and what it printed.
pub trait Run {
    /// Runs the command and asserts it succeeded; its output.
    fn ok(&mut self) -> Output;
    /// [`Run::ok`], then stdout parsed as JSON.
    fn json(&mut self) -> serde_json::Value;
    /// Runs the command and asserts it failed with an error status (not
    /// success, not a panic's 101, not a signal); its stderr.
    fn fails(&mut self) -> String;
}

impl Run for Command {
    #[track_caller]
    fn ok(&mut self) -> Output {
        let out = self
            .output()
            .unwrap_or_else(|e| panic!("cannot run {self:?}: {e}"));
        assert!(
            out.status.success(),
            "{self:?} failed ({}):\nstdout:\n{}\nstderr:\n{}",
            out.status,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        out
    }

    #[track_caller]
    fn json(&mut self) -> serde_json::Value {
        let out = self.ok();
        serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
            panic!(
                "{self:?}: stdout is not JSON ({e}):\n{}",
                String::from_utf8_lossy(&out.stdout)
            )
        })
    }

    #[track_caller]
    fn fails(&mut self) -> String {
        let out = self
            .output()
            .unwrap_or_else(|e| panic!("cannot run {self:?}: {e}"));
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(
            !out.status.success(),
            "{self:?} was accepted:\n{}",
            String::from_utf8_lossy(&out.stdout)
        );
        assert!(
            out.status.code().is_some_and(|c| c != 101),
            "{self:?} did not fail cleanly ({}): {err}",
            out.status
        );
        err
    }
}

/// Writes the box `morphwatt generate box` makes, `size` ("x,y,z" in mm,
/// centred on the origin), to `dir/name`; its path.
#[track_caller]
pub fn generated_box(dir: &Path, name: &str, size: &str) -> PathBuf {
    let path = dir.join(name);
    bin()
        .args(["generate", "box"])
        .arg(&path)
        .args(["--size", size])
        .ok();
    path
}

/// The prologue of the CLI's slicing tests: a box of `size` ("x,y,z", mm)
/// generated as `box.stl` in a fresh temporary directory, and the JSON of
/// `morphwatt slice box.stl ARGS` (`args` must ask for `--json`). The
/// directory (keep it alive while the path is used), the box's path, the JSON.
#[track_caller]
pub fn slice_box(size: &str, args: &[&str]) -> (tempfile::TempDir, PathBuf, serde_json::Value) {
    let dir = tempfile::tempdir().unwrap();
    let path = generated_box(dir.path(), "box.stl", size);
    let v = bin().arg("slice").arg(&path).args(args).json();
    (dir, path, v)
}

/// The line and the message of a parse error located at a line; panics
/// naming anything else `r` is.
#[track_caller]
pub fn parse_error_line<T: std::fmt::Debug>(r: morphwatt::Result<T>) -> (usize, String) {
    match r {
        Err(morphwatt::Error::Parse {
            location: morphwatt::error::Location::Line(n),
            message,
            ..
        }) => (n, message),
        other => panic!("expected a parse error with a line, got {other:?}"),
    }
}

/// The normal (b - a) x (c - a) of the triangle a, b, c, not normalised: its
/// length is twice the triangle's area.
pub fn tri_normal(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> [f64; 3] {
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ]
}

/// Whether `a` equals `b` to the relative tolerance `tol`: |a - b| <= tol |b|
/// (for b = 0 only a = 0 passes; NaN never does).
pub fn rel(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs()
}

/// The relative difference |a - b| / |b| (for messages and for tests that
/// report it).
pub fn rel_diff(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Asserts |got - want| <= tol |want|, naming `what` and both values.
#[track_caller]
pub fn assert_rel(got: f64, want: f64, tol: f64, what: &str) {
    assert!(
        rel(got, want, tol),
        "{what}: {got} vs {want} (relative {:.3e}, allowed {tol:.1e})",
        rel_diff(got, want)
    );
}

/// Asserts |got - want| <= tol (an absolute tolerance), naming `what`.
#[track_caller]
pub fn assert_close(got: f64, want: f64, tol: f64, what: &str) {
    assert!(
        (got - want).abs() <= tol,
        "{what}: got {got}, want {want} (|diff| {:.3e} > {tol:.1e})",
        (got - want).abs()
    );
}

/// SplitMix64 (Steele, Lea and Flood, "Fast splittable pseudorandom number
/// generators", OOPSLA 2014): reproducible test inputs without a dependency.
/// The field is the state; `Rng(seed)` starts a sequence.
pub struct Rng(pub u64);

impl Rng {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1), 53 bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// `n` values uniform in [lo, hi).
    pub fn vec(&mut self, n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n).map(|_| self.range(lo, hi)).collect()
    }

    /// A standard normal value (Box–Muller, cosine branch).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }

    /// A unit vector uniform on the sphere (a normalised normal triple).
    pub fn unit(&mut self) -> [f64; 3] {
        let v = [self.normal(), self.normal(), self.normal()];
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        [v[0] / l, v[1] / l, v[2] / l]
    }
}

/// The setting `r` was refused for: `r` must be an `InvalidSetting` error
/// (shown as an invalid argument); its field name is returned.
pub fn refused_setting<T>(r: morphwatt::Result<T>) -> &'static str {
    let Err(e) = r else { panic!("accepted") };
    assert!(e.to_string().starts_with("invalid argument: "), "{e}");
    e.setting_name()
        .unwrap_or_else(|| panic!("not about one setting: {e:?}"))
}

/// Run `prusa-slicer` with `args`; panics when it is not installed or fails
/// (with its stderr).
pub fn prusa_slicer<I, S>(args: I) -> Output
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let out = Command::new("prusa-slicer")
        .args(args)
        .output()
        .expect("prusa-slicer not found: apt-get install prusa-slicer");
    assert!(
        out.status.success(),
        "prusa-slicer failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}
