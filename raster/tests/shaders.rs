//! Every WGSL module of the renderer validated by naga (no GPU needed), and every file of the
//! library pulled in by one of them.

use std::collections::HashSet;

use gpgpu_core::validate;

#[test]
fn every_module_validates_and_covers_every_file() {
    let covered = std::cell::RefCell::new(HashSet::new());
    raster::for_each_spec(
        |s| {
            covered.borrow_mut().extend(validate::render_module(s)?);
            Ok(())
        },
        |s| {
            covered.borrow_mut().extend(validate::spec(s)?);
            Ok(())
        },
    )
    .unwrap();
    validate::coverage(&raster::SHADERS, &covered.borrow()).unwrap();
}
