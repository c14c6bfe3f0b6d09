//! Every WGSL file of the crate, under every set of constants the code uses, validated by naga
//! (no GPU needed), and every file of the library pulled in by at least one spec.

use std::collections::HashSet;

use gpgpu_core::validate;

#[test]
fn every_kernel_validates_under_every_set_of_constants_and_covers_every_file() {
    let mut covered = HashSet::new();
    let mut n = 0;
    let mut check = |spec: &gpgpu_core::KernelSpec<'_>| {
        let files = validate::spec(spec).map_err(|e| {
            gpgpu_core::Error::invalid(format!("{}: {:?}: {e}", spec.label, spec.constants))
        })?;
        covered.extend(files);
        n += 1;
        Ok(())
    };
    distmap::for_each_spec(&mut check).unwrap();
    distmap::render::for_each_spec(&mut check).unwrap();
    distmap::sdf::for_each_spec(&mut check).unwrap();
    assert!(n >= 160, "only {n} specs");
    validate::coverage(&distmap::SHADERS, &covered).unwrap();
}
