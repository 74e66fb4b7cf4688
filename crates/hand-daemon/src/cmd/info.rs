//! `hand-daemon info`: a hand description's joints, limits and mass properties.

use std::fmt::Write;
use std::path::Path;

use vm_core::{read_urdf_file, Data, PackageDirs, System};

/// A human-readable summary of a hand description: degrees of freedom with limits, frames,
/// and the total mass.
pub fn info(urdf: &Path) -> vm_core::Result<String> {
    let robot = read_urdf_file(urdf, &PackageDirs::default())?;
    let model = System::virtual_only("info", robot.mechanism).compile()?;
    let mut data = Data::new(&model);
    vm_core::forward_dynamics(&model, &mut data)?;
    let mut out = String::new();
    let frames = model.frame_names().filter(|f| f.starts_with(vm_core::VIRTUAL_PREFIX)).count();
    let _ = writeln!(
        out,
        "{}: {frames} frames, {} degrees of freedom",
        urdf.display(),
        model.n_virtual_dof()
    );
    let _ = writeln!(out, "{:<4} {:<12} {:>10} {:>10}", "q", "joint", "lower", "upper");
    for (i, name) in model.dof_names().enumerate() {
        let short = name.trim_start_matches(vm_core::VIRTUAL_PREFIX);
        let (lower, upper) = model
            .joint_limits(name)
            .map(|l| (l.lower, l.upper))
            .unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
        let _ = writeln!(out, "{i:<4} {short:<12} {lower:>10.4} {upper:>10.4}");
    }
    let _ = writeln!(out, "potential energy at q = 0 (gravity −z): {:.4} J", data.energy().potential);
    Ok(out)
}
