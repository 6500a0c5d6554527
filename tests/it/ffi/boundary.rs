//! Every export of include/morphwatt.h runs behind the panic boundary: a panic
//! injected inside it (cargo feature `ffi-panic-injection`, on for the tests
//! through the dev-dependency on this crate) comes back as `MW_ERR_INTERNAL`,
//! NULL, or the export's documented default, with a message naming the
//! export. The walk below calls every export; the header is parsed for every
//! `mw_` function, so an export the walk misses fails the test.

use morphwatt::ffi::{self, panic_injection, MwStatus};
use std::collections::BTreeSet;
use std::ffi::{c_char, CStr};
use std::ptr::{null, null_mut};

/// What an export returned.
#[derive(Debug, PartialEq)]
enum Outcome {
    Status(MwStatus),
    /// A pointer: `None` for NULL, else the C string it points to.
    Text(Option<String>),
    Version(u32),
    Nothing,
}

trait IntoOutcome {
    fn outcome(self) -> Outcome;
}

impl IntoOutcome for MwStatus {
    fn outcome(self) -> Outcome {
        Outcome::Status(self)
    }
}

impl IntoOutcome for *const c_char {
    fn outcome(self) -> Outcome {
        Outcome::Text((!self.is_null()).then(|| {
            // SAFETY: the exports return NULL or a NUL-terminated string.
            unsafe { CStr::from_ptr(self) }
                .to_string_lossy()
                .into_owned()
        }))
    }
}

impl IntoOutcome for u32 {
    fn outcome(self) -> Outcome {
        Outcome::Version(self)
    }
}

impl IntoOutcome for () {
    fn outcome(self) -> Outcome {
        Outcome::Nothing
    }
}

type Call = Box<dyn Fn() -> Outcome>;

/// `name(args)` for every export: NULL handles and outputs, zero lengths.
macro_rules! walk {
    ($($name:ident ( $($arg:expr),* );)+) => {
        vec![$((
            stringify!($name),
            // SAFETY: every pointer is NULL with a zero length; the exports
            // check them (and the armed ones panic before reading anything).
            Box::new(|| unsafe { ffi::$name($($arg),*) }.outcome()) as Call,
        )),+]
    };
}

// `mw_version` and the like are safe fns: their `unsafe` block is unused.
#[allow(unused_unsafe)]
fn every_export() -> Vec<(&'static str, Call)> {
    walk! {
        mw_version();
        mw_abi_version();
        mw_last_error();
        mw_mesh_load(null(), 0, null_mut());
        mw_mesh_from_buffers(null(), 0, null(), 0, 0, null_mut());
        mw_mesh_vertex_count(null(), null_mut());
        mw_mesh_face_count(null(), null_mut());
        mw_mesh_copy_vertices(null(), null_mut(), 0, null_mut());
        mw_mesh_copy_faces(null(), null_mut(), 0, null_mut());
        mw_mesh_copy_face_normals(null(), null_mut(), 0, null_mut());
        mw_mesh_validate(null(), null_mut());
        mw_mesh_measure(null(), null_mut());
        mw_mesh_save(null(), null(), 0);
        mw_mesh_free(null_mut());
        mw_material_lookup(null(), null_mut());
        mw_melting_energy(null(), 0.0, 0.0, 0.0, null_mut());
        mw_printer_lookup(null(), null_mut());
        mw_print_settings_default(null(), null_mut());
        mw_energy_estimate(null(), null(), null(), null(), null_mut());
        mw_energy_summary(null(), null_mut());
        mw_energy_warnings(null(), null_mut());
        mw_energy_layer(null(), 0, null_mut());
        mw_energy_free(null_mut());
        mw_gcode_estimate(null(), null(), null(), null_mut());
        mw_gcode_summary(null(), null_mut());
        mw_gcode_layer(null(), 0, null_mut());
        mw_gcode_free(null_mut());
        mw_integrate(null(), null(), 0, 0.0, null_mut());
        mw_integrate_windows(null(), null(), 0, null(), 0, null_mut(), 0, null_mut());
        mw_chain_new(null(), 0, 0, null_mut());
        mw_chain_from_json(null(), null_mut());
        mw_chain_dof(null(), null_mut());
        mw_chain_fk(null(), null(), 0, null_mut(), null_mut(), 0, null_mut());
        mw_chain_jacobian(null(), null(), 0, null_mut(), 0, null_mut());
        mw_chain_free(null_mut());
        mw_morph_settings_default(null_mut());
        mw_morpher_new(null(), null(), null(), 0, null(), 0, null(), 0, null_mut());
        mw_morpher_setup(null(), null_mut());
        mw_morpher_solve(null_mut(), null(), 0, null_mut(), 0, null_mut(), null_mut());
        mw_morpher_solve_mesh(null_mut(), null(), 0, null_mut(), null_mut());
        mw_morpher_arap_energies(null(), null_mut(), 0, null_mut());
        mw_morpher_free(null_mut());
        mw_mvee(null(), 0, 0.0, null_mut());
        mw_rig_load(null(), null_mut());
        mw_rig_dof(null(), null_mut());
        mw_rig_joint_name(null(), 0);
        mw_rig_limits(null(), null_mut(), 0, null_mut());
        mw_rig_preset_count(null(), null_mut());
        mw_rig_preset_name(null(), 0);
        mw_rig_preset(null(), null(), 0.0, null_mut(), 0, null_mut());
        mw_rig_free(null_mut());
        mw_poser_new(null(), null(), null(), null_mut());
        mw_poser_pose(null_mut(), null(), 0, 0, null_mut(), null_mut());
        mw_poser_free(null_mut());
        mw_grasp_space(null(), null(), null(), 0, 0.0, false, null_mut());
        mw_grasp_space_summary(null(), null_mut());
        mw_grasp_space_ellipsoid(null(), 0, null_mut(), null_mut(), null_mut());
        mw_grasp_space_hull(null(), null_mut());
        mw_grasp_space_fit(null(), null(), 0, null_mut());
        mw_grasp_space_free(null_mut());
        mw_slice_settings_default(null_mut());
        mw_slice(null(), null(), null_mut());
        mw_slices_summary(null(), null_mut());
        mw_slices_layer(null(), 0, null_mut());
        mw_slices_loop(null(), 0, 0, null_mut(), null_mut(), 0, null_mut());
        mw_slices_mask(null(), 0, 0, 0, 0, null_mut(), 0, null_mut(), null_mut());
        mw_slices_free(null_mut());
        mw_mask_gray(null(), 0, null_mut(), 0, null_mut());
        mw_mask_png(null(), 0, null_mut(), 0, null_mut());
        mw_infill_settings_default(null_mut());
        mw_slices_toolpaths(null(), null(), null_mut());
        mw_toolpaths_summary(null(), null_mut());
        mw_toolpaths_layer(null(), 0, null_mut());
        mw_toolpaths_path(null(), 0, 0, null_mut(), 0, null_mut());
        mw_toolpaths_free(null_mut());
        mw_support_settings_default(null_mut());
        mw_supports(null(), null(), null_mut());
        mw_supports_summary(null(), null_mut());
        mw_supports_columns(null(), null_mut(), 0, null_mut());
        mw_supports_free(null_mut());
    }
}

/// The value an export returns after a caught panic (as its doc says).
fn panic_default(name: &str) -> Outcome {
    match name {
        "mw_version" | "mw_last_error" => Outcome::Text(Some(String::new())),
        "mw_abi_version" => Outcome::Version(0),
        "mw_rig_joint_name" | "mw_rig_preset_name" => Outcome::Text(None),
        n if n.ends_with("_free") => Outcome::Nothing,
        _ => Outcome::Status(MwStatus::MW_ERR_INTERNAL),
    }
}

fn last_error() -> String {
    // SAFETY: never NULL, NUL-terminated.
    unsafe { CStr::from_ptr(ffi::mw_last_error()) }
        .to_string_lossy()
        .into_owned()
}

/// Clear this thread's message with a call that succeeds.
fn clear_message() {
    let mut s = std::mem::MaybeUninit::uninit();
    // SAFETY: `s` is writable.
    let st = unsafe { ffi::mw_morph_settings_default(s.as_mut_ptr()) };
    assert_eq!(st, MwStatus::MW_OK);
    assert_eq!(last_error(), "");
}

/// The `mw_` functions the header declares (not those its comments name).
fn header_exports() -> BTreeSet<String> {
    let h = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/include/morphwatt.h"))
        .expect("include/morphwatt.h");
    let mut names = BTreeSet::new();
    for line in h.lines() {
        let t = line.trim_start();
        if t.starts_with('*') || t.starts_with("/*") || t.starts_with('#') {
            continue; // the block comment's example, preprocessor lines
        }
        let code = line.split("//").next().unwrap_or("");
        let Some(open) = code.find('(') else { continue };
        let before = &code[..open];
        if let Some(start) = before.rfind("mw_") {
            let name = &before[start..];
            let is_decl = before[..start]
                .trim_end()
                .ends_with(|c: char| c.is_ascii_alphanumeric() || c == '*' || c == '_');
            if is_decl && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                names.insert(name.to_string());
            }
        }
    }
    names
}

#[test]
fn the_walk_covers_every_export_in_the_header() {
    let header = header_exports();
    let walked: BTreeSet<String> = every_export().iter().map(|(n, _)| n.to_string()).collect();
    assert!(header.len() >= 70, "parsed only {} exports", header.len());
    let missing: Vec<_> = header.difference(&walked).collect();
    let extra: Vec<_> = walked.difference(&header).collect();
    assert!(
        missing.is_empty(),
        "exports in include/morphwatt.h that tests/ffi_boundary.rs does not walk: {missing:?}"
    );
    assert!(extra.is_empty(), "walked but not in the header: {extra:?}");
}

#[test]
fn a_panic_inside_any_export_comes_back_as_its_failure_value() {
    // The injected panics are expected: keep the default hook for others.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let injected = info
            .payload()
            .downcast_ref::<String>()
            .is_some_and(|s| s.starts_with("injected panic in "));
        if !injected {
            hook(info);
        }
    }));
    for (name, call) in every_export() {
        clear_message();
        panic_injection::arm(name);
        let got = call();
        assert_eq!(
            panic_injection::armed(),
            None,
            "{name} never entered its boundary"
        );
        assert_eq!(got, panic_default(name), "{name} after a panic");
        let msg = last_error();
        assert!(
            msg.starts_with("internal error") && msg.contains(&format!("injected panic in {name}")),
            "{name}: mw_last_error() = {msg:?}"
        );
    }
}

#[test]
fn null_arguments_are_refused_never_ok_never_internal() {
    for (name, call) in every_export() {
        clear_message();
        match call() {
            Outcome::Status(s) => {
                assert!(
                    s != MwStatus::MW_OK && s != MwStatus::MW_ERR_INTERNAL,
                    "{name} with NULL arguments: {s:?}"
                );
                assert!(!last_error().is_empty(), "{name}: no message");
            }
            Outcome::Text(None) => assert!(!last_error().is_empty(), "{name}: no message"),
            Outcome::Text(Some(t)) => {
                assert!(
                    name == "mw_version" || name == "mw_last_error",
                    "{name}: {t}"
                )
            }
            Outcome::Version(v) => assert_eq!(v, ffi::MW_ABI_VERSION),
            Outcome::Nothing => assert_eq!(last_error(), "", "{name}(NULL) set a message"),
        }
    }
}
