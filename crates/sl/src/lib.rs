//! The RenderMan Shading Language (RISpec 3.2, chapters 11-15): a
//! compiler from RSL source to a typed IR, and a VM that runs a compiled
//! shader over a whole grid of points at once.
//!
//! ```
//! use sl::{compile_source, Globals, Instance, NoServices, Env, run};
//! let shader = compile_source("t.sl", "surface t(float k = 2) { Ci = k * Cs; }").unwrap();
//! let compiled = shader.variant(&[]).unwrap();
//! let (inst, _) = Instance::new(compiled.clone(), &[], glam::Mat4::IDENTITY);
//! let mut g = Globals { nu: 2, nv: 1, ..Default::default() };
//! g.set_var("Cs", vec![0.5, 0.5, 0.25, 0.25, 1.0, 1.0]);
//! let env = Env { services: &NoServices, lights: &[], peers: &[] };
//! let out = run(&inst, &g, &env);
//! assert_eq!(out.global(&compiled, "Ci").unwrap(), vec![1.0, 1.0, 0.5, 0.5, 2.0, 2.0]);
//! ```

pub mod ast;
pub mod builtins;
mod calls;
pub mod diag;
pub mod ir;
pub mod lex;
pub mod lower;
mod ops;
pub mod opt;
pub mod parse;
pub mod pp;
pub mod stdlib;
pub mod types;
pub mod vm;

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

pub use ast::ShaderKind;
pub use diag::{CompileError, Diagnostic, Span};
pub use lower::Compiled;
pub use pp::{FsLoader, Loader};
pub use vm::{run, run_taking, Env, Frame, Globals, Instance, NoServices, RunResult, Services, Value};

/// A parsed and checked shader, ready to be specialised: parameters bound
/// to varying primitive variables need their own compiled variant.
#[derive(Debug)]
pub struct Shader {
    program: ast::Program,
    index: usize,
    sources: diag::Sources,
    variants: Mutex<HashMap<Vec<String>, Arc<Compiled>>>,
}

impl Shader {
    /// The shader's name.
    pub fn name(&self) -> &str {
        &self.program.shaders[self.index].name
    }

    /// Its kind.
    pub fn kind(&self) -> ShaderKind {
        self.program.shaders[self.index].kind
    }

    /// Parameter names.
    pub fn param_names(&self) -> Vec<String> {
        self.program.shaders[self.index].params.iter().map(|p| p.name.clone()).collect()
    }

    /// The compiled form with the parameters `varying` made varying.
    pub fn variant(&self, varying: &[String]) -> Result<Arc<Compiled>, CompileError> {
        let mut key: Vec<String> = varying
            .iter()
            .filter(|v| self.program.shaders[self.index].params.iter().any(|p| &p.name == *v))
            .cloned()
            .collect();
        key.sort();
        key.dedup();
        let mut cache = self.variants.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(c) = cache.get(&key) {
            return Ok(c.clone());
        }
        let c = lower::lower(&self.program, &self.program.shaders[self.index], &key)
            .map_err(|diagnostics| CompileError { diagnostics, sources: self.sources.clone() })?;
        let c = Arc::new(c);
        cache.insert(key, c.clone());
        Ok(c)
    }
}

/// Compiles `text` (the file `name`), reading includes with `loader`.
/// The file must define exactly one shader.
pub fn compile(name: &str, text: &str, loader: &dyn Loader) -> Result<Shader, CompileError> {
    let mut pp = pp::Preprocessor::new(loader);
    let toks = pp.run(name, text);
    let fail = |diagnostics: Vec<Diagnostic>, sources: diag::Sources| CompileError { diagnostics, sources };
    if !pp.errors.is_empty() {
        return Err(fail(pp.errors, pp.sources));
    }
    let program = parse::parse(&toks).map_err(|d| fail(vec![d], pp.sources.clone()))?;
    match program.shaders.len() {
        1 => {}
        0 => {
            let span = toks.first().map(|t| t.span).unwrap_or_default();
            return Err(fail(vec![Diagnostic::new(span, "no shader in this file")], pp.sources));
        }
        _ => {
            let span = program.shaders[1].span;
            return Err(fail(vec![Diagnostic::new(span, "more than one shader in this file")], pp.sources));
        }
    }
    let shader = Shader { program, index: 0, sources: pp.sources, variants: Mutex::new(HashMap::new()) };
    // Check the default variant now, so errors surface at compile time.
    let c = shader.variant(&[])?;
    shader.variants.lock().unwrap_or_else(|e| e.into_inner()).insert(Vec::new(), c);
    Ok(shader)
}

/// Compiles source text with includes from the file system (relative to
/// `name`'s folder) and the shipped headers.
pub fn compile_source(name: &str, text: &str) -> Result<Shader, CompileError> {
    compile(name, text, &stdlib::StdLoader::default())
}
