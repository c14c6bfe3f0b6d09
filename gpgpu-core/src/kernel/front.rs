//! From a spec to a validated naga module: includes expanded, defines and constants applied,
//! compile errors mapped back to the file and line the user wrote.

use wgpu::naga;

use crate::error::{Error, Result, SourceLocation};
use crate::reflect::{OverrideKind, override_kind};
use crate::shader::Expanded;
use crate::spec::{KernelSpec, Value};
use crate::types::ScalarKind;

fn locate(exp: &Expanded, loc: Option<naga::SourceLocation>) -> Option<SourceLocation> {
    let loc = loc?;
    let (file, line) = exp.origin(loc.line_number);
    let text = exp
        .source
        .lines()
        .nth(loc.line_number.saturating_sub(1) as usize)
        .unwrap_or("")
        .to_string();
    Some(SourceLocation {
        file,
        line,
        column: loc.line_position,
        text,
    })
}

fn compile_error(
    label: &str,
    exp: &Expanded,
    loc: Option<naga::SourceLocation>,
    message: String,
) -> Error {
    match locate(exp, loc) {
        Some(location) => Error::ShaderCompile {
            label: label.into(),
            location,
            message,
        },
        None => Error::ShaderInvalid {
            label: label.into(),
            message,
        },
    }
}

fn error_chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cur = e.source();
    while let Some(c) = cur {
        s.push_str(": ");
        s.push_str(&c.to_string());
        cur = c.source();
    }
    s
}

/// A parsed, validated module with its overrides applied: what [`compile`] and the shader
/// validation tests share.
pub(crate) struct Module {
    pub exp: Expanded,
    /// As written (every binding the module declares).
    pub module: naga::Module,
    /// Overrides applied and the module compacted (override-sized arrays have sizes).
    pub resolved: naga::Module,
}

/// Expands, parses and validates `spec`'s source, checks its constants against the module's
/// overrides and applies them.
pub(crate) fn front(registry: &crate::shader::Registry, spec: &KernelSpec<'_>) -> Result<Module> {
    let label = spec.label;
    let mut prelude: Vec<String> = spec
        .includes
        .iter()
        .map(|i| format!("#include \"{i}\""))
        .collect();
    for (k, v) in spec.defines {
        prelude.push(format!(
            "const {k}: {} = {};",
            v.wgsl_type(),
            v.wgsl_literal()
        ));
    }
    let exp = registry.expand(label, &prelude, spec.source)?;
    // naga first: its errors carry spans that map back to the lines the user wrote.
    let module = naga::front::wgsl::parse_str(&exp.source).map_err(|e| {
        compile_error(
            label,
            &exp,
            e.location(&exp.source),
            e.message().to_string(),
        )
    })?;
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .map_err(|e| {
        compile_error(
            label,
            &exp,
            e.location(&exp.source),
            error_chain(e.as_inner()),
        )
    })?;

    // naga cannot apply overrides to an array length that is an override expression other
    // than a plain name (it panics), though WGSL allows one: refuse it with the way round it.
    if module
        .overrides
        .iter()
        .any(|(_, o)| o.name.is_none() && o.id.is_none())
    {
        return Err(Error::ShaderInvalid {
            label: label.into(),
            message: "an array's length is an override expression (such as `2u * WG`), which \
                      wgpu's shader translator cannot specialise: declare it as an override of \
                      its own (`override N: u32 = 2u * WG;`) and use `array<T, N>`"
                .into(),
        });
    }
    let mut constants = naga::back::PipelineConstants::default();
    for (k, v) in spec.constants {
        let o = module.overrides.iter().find(|(_, o)| {
            o.name.as_deref() == Some(*k) || o.id.map(|i| i.to_string()).as_deref() == Some(*k)
        });
        let Some((_, o)) = o else {
            let names: Vec<_> = module
                .overrides
                .iter()
                .filter_map(|(_, o)| o.name.clone())
                .collect();
            return Err(Error::invalid(format!(
                "{label}: no `override` named {k:?} (overrides: {})",
                if names.is_empty() {
                    "none".into()
                } else {
                    names.join(", ")
                }
            )));
        };
        let fits = matches!(
            (override_kind(&module, o), v),
            (Some(OverrideKind::Bool), Value::Bool(_))
                | (Some(OverrideKind::Scalar(ScalarKind::U32)), Value::U32(_))
                | (Some(OverrideKind::Scalar(ScalarKind::I32)), Value::I32(_))
                | (Some(OverrideKind::Scalar(ScalarKind::F32)), Value::F32(_))
        );
        if !fits {
            return Err(Error::invalid(format!(
                "{label}: `override {k}` is {} in WGSL, given {} {}",
                override_kind(&module, o).map_or("of a type the layer cannot set", |t| t.wgsl()),
                v.wgsl_type(),
                v.wgsl_literal()
            )));
        }
        constants.insert(k.to_string(), v.as_f64());
    }
    let (resolved, _) =
        naga::back::pipeline_constants::process_overrides(&module, &info, None, &constants)
            .map_err(|e| Error::ShaderInvalid {
                label: label.into(),
                message: error_chain(&e),
            })?;
    let resolved = resolved.into_owned();
    Ok(Module {
        exp,
        module,
        resolved,
    })
}

pub(crate) fn entry_point<'m>(
    m: &'m Module,
    spec: &KernelSpec<'_>,
) -> Result<&'m naga::EntryPoint> {
    m.resolved
        .entry_points
        .iter()
        .find(|e| e.name == spec.entry && e.stage == naga::ShaderStage::Compute)
        .ok_or_else(|| Error::NoEntryPoint {
            label: spec.label.into(),
            entry: spec.entry.into(),
            available: m
                .module
                .entry_points
                .iter()
                .filter(|e| e.stage == naga::ShaderStage::Compute)
                .map(|e| e.name.clone())
                .collect::<Vec<_>>()
                .join(", "),
        })
}
