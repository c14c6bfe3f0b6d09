//! Elementwise kernels from an expression, as CuPy's `ElementwiseKernel`: the layer writes the
//! index, the bounds check, the bindings and the scalar arguments' struct around a body such as
//! `y = a * x + y;`.

use crate::binding::Binding;
use crate::buffer::Buffer;
use crate::error::{Error, Result};
use crate::gpu::Gpu;
use crate::kernel::Kernel;
use crate::recorder::{Recorder, Timings};
use crate::spec::{KernelSpec, Value};
use crate::types::GpuType;

/// Invocations per workgroup of the generated kernel.
const WG: u32 = 256;

#[derive(Debug, Clone)]
struct Param {
    name: String,
    /// The element type (`f32`, `vec4<f32>`, ...).
    ty: String,
    array: bool,
    output: bool,
}

/// An elementwise kernel: `outputs[i] = f(inputs[i], scalars)` for every `i` below the arrays'
/// common length.
///
/// ```no_run
/// use gpgpu_core::{Buffer, Elementwise, ElementwiseArgs, Gpu};
/// # fn main() -> gpgpu_core::Result<()> {
/// let gpu = Gpu::new()?;
/// let saxpy = Elementwise::new(&gpu, "saxpy", "x: array<f32>, a: f32", "y: array<f32>", "y = a * x + y;")?;
/// let x = Buffer::from_slice(&gpu, &[1.0f32, 2.0, 3.0])?;
/// let y = Buffer::from_slice(&gpu, &[1.0f32, 1.0, 1.0])?;
/// saxpy.run(&ElementwiseArgs::new().array("x", &x).scalar("a", 2.0f32).array("y", &y))?;
/// assert_eq!(y.read_blocking()?, [3.0, 5.0, 7.0]);
/// # Ok(()) }
/// ```
#[derive(Debug)]
pub struct Elementwise {
    gpu: Gpu,
    name: String,
    params: Vec<Param>,
    kernel: Kernel,
}

/// The arguments of one call of an [`Elementwise`] kernel, by parameter name.
#[derive(Default)]
pub struct ElementwiseArgs<'a> {
    arrays: Vec<(&'a str, Binding<'a>, usize)>,
    scalars: Vec<(&'a str, Value)>,
}

impl<'a> ElementwiseArgs<'a> {
    /// No arguments yet.
    pub fn new() -> Self {
        Self::default()
    }
    /// Binds array parameter `name` to `buf`.
    pub fn array<T: GpuType>(mut self, name: &'a str, buf: &'a Buffer<T>) -> Self {
        self.arrays.push((name, buf.binding(), buf.len()));
        self
    }
    /// Sets scalar parameter `name`.
    pub fn scalar(mut self, name: &'a str, v: impl Into<Value>) -> Self {
        self.scalars.push((name, v.into()));
        self
    }
}

fn is_ident(s: &str) -> bool {
    let mut c = s.chars();
    c.next()
        .is_some_and(|f| f.is_ascii_alphabetic() || f == '_')
        && c.all(|x| x.is_ascii_alphanumeric() || x == '_')
}

/// Parses `name: type, name: array<type>, ...`.
fn parse_params(kernel: &str, list: &str, output: bool) -> Result<Vec<Param>> {
    let mut out = Vec::new();
    // Split on commas outside angle brackets (`array<vec4<f32>>` holds none, `mat2x2<f32>` none).
    let mut depth = 0i32;
    let mut start = 0;
    let mut items = Vec::new();
    for (i, ch) in list.char_indices() {
        match ch {
            '<' => depth += 1,
            '>' => depth -= 1,
            ',' if depth == 0 => {
                items.push(&list[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    items.push(&list[start..]);
    for item in items.into_iter().map(str::trim).filter(|s| !s.is_empty()) {
        let Some((name, ty)) = item.split_once(':') else {
            return Err(Error::invalid(format!(
                "{kernel}: parameter {item:?} must read `name: type` (`x: array<f32>` for an array, `a: f32` for a scalar)"
            )));
        };
        let (name, ty) = (name.trim(), ty.trim());
        if !is_ident(name) || name.starts_with("gpgpu") || name == "i" || name == "n" {
            return Err(Error::invalid(format!(
                "{kernel}: {name:?} cannot name a parameter (an identifier, not `i`, `n` or one starting `gpgpu`)"
            )));
        }
        let (array, elem) = match ty.strip_prefix("array<").and_then(|t| t.strip_suffix('>')) {
            Some(e) => (true, e.trim().to_string()),
            None => (false, ty.to_string()),
        };
        if output && !array {
            return Err(Error::invalid(format!(
                "{kernel}: output {name:?} must be an array (`{name}: array<{elem}>`)"
            )));
        }
        if !array && !matches!(elem.as_str(), "f32" | "u32" | "i32") {
            return Err(Error::invalid(format!(
                "{kernel}: scalar parameter {name:?} is `{elem}`; scalars are f32, u32 or i32"
            )));
        }
        if out.iter().any(|p: &Param| p.name == name) {
            return Err(Error::invalid(format!(
                "{kernel}: parameter {name:?} is declared twice"
            )));
        }
        out.push(Param {
            name: name.to_string(),
            ty: elem,
            array,
            output,
        });
    }
    Ok(out)
}

/// Whether `body` reads `name` (any use but the left side of a first `name =`).
fn reads(body: &str, name: &str) -> bool {
    let bytes = body.as_bytes();
    let mut uses = Vec::new();
    let mut at = 0;
    while let Some(p) = body[at..].find(name) {
        let s = at + p;
        let e = s + name.len();
        let before = s == 0 || !(bytes[s - 1].is_ascii_alphanumeric() || bytes[s - 1] == b'_');
        let after = e == body.len() || !(bytes[e].is_ascii_alphanumeric() || bytes[e] == b'_');
        if before && after {
            uses.push(e);
        }
        at = e;
    }
    match uses.as_slice() {
        [] => false,
        [e] => {
            let rest = body[*e..].trim_start();
            !rest.starts_with('=') || rest.starts_with("==")
        }
        _ => true,
    }
}

impl Elementwise {
    /// A kernel named `name` over `inputs` and `outputs` (comma lists of `name: array<T>` and,
    /// for inputs, scalars `name: T`), running `body` for every index. In the body each array
    /// parameter is its element at the index (outputs are `var`s holding the current element,
    /// written back after the body), scalars are values, `i` is the index and `n` the length.
    pub fn new(gpu: &Gpu, name: &str, inputs: &str, outputs: &str, body: &str) -> Result<Self> {
        let mut params = parse_params(name, inputs, false)?;
        let outs = parse_params(name, outputs, true)?;
        if outs.is_empty() {
            return Err(Error::invalid(format!(
                "{name}: an elementwise kernel needs an output"
            )));
        }
        for o in &outs {
            if params.iter().any(|p| p.name == o.name) {
                return Err(Error::invalid(format!(
                    "{name}: {:?} is both an input and an output (an output is read as well as written)",
                    o.name
                )));
            }
        }
        params.extend(outs);
        let source = Self::source(&params, body);
        let kernel = gpu.kernel(
            &KernelSpec::new(name, &source, "main")
                .includes(&["gpgpu/index.wgsl"])
                .constants(&[("GPGPU_WG", Value::U32(WG))]),
        )?;
        Ok(Self {
            gpu: gpu.clone(),
            name: name.to_string(),
            params,
            kernel,
        })
    }

    fn source(params: &[Param], body: &str) -> String {
        let mut s = String::from("struct GpgpuArgs {\n    n: u32,\n");
        for p in params.iter().filter(|p| !p.array) {
            s += &format!("    {}: {},\n", p.name, p.ty);
        }
        s += "}\n";
        let mut b = 0;
        for p in params.iter().filter(|p| p.array) {
            let access = if p.output { "read_write" } else { "read" };
            s += &format!(
                "@group(0) @binding({b}) var<storage, {access}> gpgpu_{}: array<{}>;\n",
                p.name, p.ty
            );
            b += 1;
        }
        s += &format!("@group(0) @binding({b}) var<uniform> gpgpu_args: GpgpuArgs;\n");
        s += "override GPGPU_WG: u32 = 256u;\n\
              @compute @workgroup_size(GPGPU_WG)\n\
              fn main(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,\n\
              \x20       @builtin(local_invocation_index) li: u32) {\n\
              \x20   let i = gpgpu_linear_index(wid, nwg, li, GPGPU_WG);\n\
              \x20   let n = gpgpu_args.n;\n\
              \x20   if i >= n { return; }\n";
        for p in params {
            s += &match (p.array, p.output) {
                (true, false) => format!("    let {0} = gpgpu_{0}[i];\n", p.name),
                (true, true) if reads(body, &p.name) => {
                    format!("    var {0} = gpgpu_{0}[i];\n", p.name)
                }
                (true, true) => format!("    var {}: {};\n", p.name, p.ty),
                (false, _) => format!("    let {0} = gpgpu_args.{0};\n", p.name),
            };
        }
        s += "    {\n";
        for line in body.lines() {
            s += &format!("        {line}\n");
        }
        s += "    }\n";
        for p in params.iter().filter(|p| p.output) {
            s += &format!("    gpgpu_{0}[i] = {0};\n", p.name);
        }
        s += "}\n";
        s
    }

    /// The compiled kernel.
    pub fn kernel(&self) -> &Kernel {
        &self.kernel
    }

    /// Binds `args` (every parameter once) and returns the bind group and the element count.
    pub fn bind(&self, args: &ElementwiseArgs<'_>) -> Result<(wgpu::BindGroup, usize)> {
        let name = &self.name;
        let mut n = None::<(usize, &str)>;
        let mut named = Vec::new();
        for p in &self.params {
            if p.array {
                let Some((_, b, len)) = args.arrays.iter().find(|(k, ..)| *k == p.name) else {
                    return Err(Error::invalid(format!(
                        "{name}: no buffer given for array parameter `{}`",
                        p.name
                    )));
                };
                match n {
                    Some((m, other)) if m != *len => {
                        return Err(Error::invalid(format!(
                            "{name}: `{}` holds {len} elements, `{other}` {m}: every array must have the same length",
                            p.name
                        )));
                    }
                    _ => n = Some((*len, p.name.as_str())),
                }
                named.push((format!("gpgpu_{}", p.name), b.clone()));
            } else if !args.scalars.iter().any(|(k, _)| *k == p.name) {
                return Err(Error::invalid(format!(
                    "{name}: no value given for scalar parameter `{}: {}`",
                    p.name, p.ty
                )));
            }
        }
        let given = args.arrays.iter().map(|(k, ..)| k);
        for k in given.chain(args.scalars.iter().map(|(k, _)| k)) {
            if !self.params.iter().any(|p| p.name == *k) {
                return Err(Error::invalid(format!(
                    "{name}: there is no parameter `{k}` (parameters: {})",
                    self.params
                        .iter()
                        .map(|p| p.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )));
            }
        }
        let n = n.map_or(0, |(n, _)| n);
        let count = u32::try_from(n).map_err(|_| {
            Error::invalid(format!(
                "{name}: {n} elements are more than an elementwise kernel indexes (u32)"
            ))
        })?;
        let mut scalars = vec![("n", Value::U32(count))];
        scalars.extend(args.scalars.iter().copied());
        let mut list: Vec<(&str, Binding<'_>)> =
            named.iter().map(|(k, b)| (k.as_str(), b.clone())).collect();
        list.push(("gpgpu_args", Binding::Args(&scalars)));
        // The generated bindings are the parameters with a prefix; errors name the parameters.
        let bg = self.kernel.bind_named(&list).map_err(|e| match e {
            Error::Invalid(m) => Error::Invalid(m.replace("`gpgpu_", "`")),
            other => other,
        })?;
        Ok((bg, n))
    }

    /// Records one call into `rec`.
    pub fn record(&self, rec: &mut Recorder, args: &ElementwiseArgs<'_>) -> Result<()> {
        let (bg, n) = self.bind(args)?;
        rec.dispatch_1d(&self.kernel, &[&bg], n as u64)
    }

    /// Runs one call and waits for it.
    pub fn run(&self, args: &ElementwiseArgs<'_>) -> Result<Timings> {
        let mut rec = self.gpu.recorder();
        self.record(&mut rec, args)?;
        rec.run()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outputs_written_only_are_not_loaded() {
        assert!(reads("y = a * x + y;", "y"));
        assert!(!reads("y = a * x;", "y"));
        assert!(reads("if y == 0.0 { y = 1.0; }", "y"));
        assert!(!reads("yy = 1.0; y = 2.0;", "y"));
    }

    #[test]
    fn parameters_are_parsed_and_bad_ones_named() {
        let p = parse_params("k", "x: array<vec4<f32>>, a: f32", false).unwrap();
        assert_eq!(p.len(), 2);
        assert!(p[0].array && p[0].ty == "vec4<f32>" && !p[1].array);
        for bad in [
            "x f32",
            "i: f32",
            "gpgpu_x: f32",
            "v: vec4<f32>",
            "x: f32, x: u32",
        ] {
            assert!(parse_params("k", bad, false).is_err(), "{bad}");
        }
        assert!(parse_params("k", "y: f32", true).is_err());
    }
}
