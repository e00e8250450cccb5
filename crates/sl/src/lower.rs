//! Type checking and lowering of the syntax tree to IR.
//!
//! User functions are inlined at each call, specialised for the detail of
//! their arguments. Local variables declared without `uniform`/`varying`
//! get the detail they need: lowering starts by assuming every such
//! variable uniform, marks those that receive a varying value (or are
//! assigned under varying control flow), and runs again until nothing
//! changes — so loop counters and other per-grid values are computed once
//! per grid, not once per point.

use std::collections::{HashMap, HashSet};
use std::sync::Arc;

use crate::ast::*;
use crate::builtins::{self, ArgInfo, Bi};
use crate::diag::{Diagnostic, Span};
use crate::ir::*;
use crate::types::{Base, Detail, Ty};

/// The global variables a shader can see.
pub const GLOBALS: &[(&str, Ty, bool)] = &[
    ("P", Ty::POINT, true),
    ("N", Ty::NORMAL, true),
    ("Ng", Ty::NORMAL, true),
    ("I", Ty::VECTOR, true),
    ("E", Ty::POINT, false),
    ("s", Ty::FLOAT, true),
    ("t", Ty::FLOAT, true),
    ("u", Ty::FLOAT, true),
    ("v", Ty::FLOAT, true),
    ("du", Ty::FLOAT, false),
    ("dv", Ty::FLOAT, false),
    ("dPdu", Ty::VECTOR, true),
    ("dPdv", Ty::VECTOR, true),
    ("Cs", Ty::COLOR, true),
    ("Os", Ty::COLOR, true),
    ("Ci", Ty::COLOR, true),
    ("Oi", Ty::COLOR, true),
    ("L", Ty::VECTOR, true),
    ("Cl", Ty::COLOR, true),
    ("Ol", Ty::COLOR, true),
    ("Ps", Ty::POINT, true),
    ("ncomps", Ty::FLOAT, false),
    ("time", Ty::FLOAT, false),
    ("dtime", Ty::FLOAT, false),
    ("alpha", Ty::FLOAT, true),
    ("dPdtime", Ty::VECTOR, true),
];

/// A shader parameter of a compiled shader.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamInfo {
    /// Name.
    pub name: String,
    /// Register holding it.
    pub reg: Reg,
    /// Type.
    pub ty: Ty,
    /// Whether it is varying.
    pub varying: bool,
    /// `output`.
    pub output: bool,
    /// Code computing the default (run when the instance gives no value).
    pub default: Vec<Node>,
}

/// A shader compiled to IR.
#[derive(Clone, Debug, PartialEq)]
pub struct Compiled {
    /// Kind.
    pub kind: ShaderKind,
    /// Name.
    pub name: String,
    /// Every register.
    pub regs: Vec<RegInfo>,
    /// Parameters in declaration order.
    pub params: Vec<ParamInfo>,
    /// Global variables used, with their registers.
    pub globals: Vec<(&'static str, Reg)>,
    /// The body.
    pub code: Vec<Node>,
    /// Whether the shader can observe how its surface is parametrised:
    /// it names `u`, `v`, `s`, `t`, `du`, `dv`, `dPdu` or `dPdv`, or calls
    /// `texture` without coordinates (which reads `s` and `t`) or `bump`.
    /// A shader that does not sees the same surface however the renderer
    /// lays its grid out (see the renderer's sphere caps): its derivatives
    /// (`Du`, `Dv`, `area`, `calculatenormal`) are differences over the
    /// grid, right for any parametrisation.
    pub parametric: bool,
}

/// See [`Compiled::parametric`].
fn reads_parametrisation(globals: &[(&'static str, Reg)], code: &[Node], params: &[ParamInfo]) -> bool {
    const NAMES: [&str; 8] = ["u", "v", "s", "t", "du", "dv", "dPdu", "dPdv"];
    if globals.iter().any(|g| NAMES.contains(&g.0)) {
        return true;
    }
    let mut found = false;
    let mut look = |i: &Inst| {
        if let Inst::Call { f, .. } = i {
            found |= matches!(f, Bi::Texture { coords: 0, .. } | Bi::Bump);
        }
    };
    Node::visit_insts(code, &mut look);
    for p in params {
        Node::visit_insts(&p.default, &mut look);
    }
    found
}

impl Compiled {
    /// The register of global `name`, if the shader uses it.
    pub fn global(&self, name: &str) -> Option<Reg> {
        self.globals.iter().find(|g| g.0 == name).map(|g| g.1)
    }
}

#[derive(Clone, Debug)]
struct Var {
    reg: Reg,
    ty: Ty,
    varying: bool,
    /// Declared uniform/varying explicitly (else inferred).
    explicit: bool,
    readonly: bool,
    key: (Span, String),
}

#[derive(Clone, Copy)]
struct Val {
    reg: Reg,
    ty: Ty,
    varying: bool,
}

struct FnCtx {
    name: String,
    ret: Option<Var>,
    loops_at_entry: usize,
    diverged: bool,
}

struct LoopCtx {
    ctl_at_entry: usize,
    diverged: bool,
    assigned: Vec<(Span, String)>,
}

enum Scope<'p> {
    Vars(Vec<(String, Var)>),
    Func(String, &'p Function),
    /// Names below this are not visible except through `extern`.
    Floor,
}

struct Lower<'p> {
    prog: &'p Program,
    kind: ShaderKind,
    regs: Vec<RegInfo>,
    consts: HashMap<Reg, Arc<[f32]>>,
    strconsts: HashMap<Reg, Arc<str>>,
    scopes: Vec<Scope<'p>>,
    globals: Vec<(&'static str, Reg)>,
    code: Vec<Vec<Node>>,
    errors: Vec<Diagnostic>,
    ctl: usize,
    fns: Vec<FnCtx>,
    loops: Vec<LoopCtx>,
    varying_vars: HashSet<(Span, String)>,
    marked: bool,
}

type R<T> = Result<T, ()>;

/// Lowers shader `def` of `prog`. `varying_params` names parameters to make
/// varying (primitive variables bound to them).
pub fn lower(prog: &Program, def: &ShaderDef, varying_params: &[String]) -> Result<Compiled, Vec<Diagnostic>> {
    let mut varying_vars: HashSet<(Span, String)> = HashSet::new();
    for _ in 0..64 {
        let mut l = Lower {
            prog,
            kind: def.kind,
            regs: Vec::new(),
            consts: HashMap::new(),
            strconsts: HashMap::new(),
            scopes: vec![Scope::Vars(Vec::new())],
            globals: Vec::new(),
            code: vec![Vec::new()],
            errors: Vec::new(),
            ctl: 0,
            fns: Vec::new(),
            loops: Vec::new(),
            varying_vars: varying_vars.clone(),
            marked: false,
        };
        let mut params = Vec::new();
        for p in &def.params {
            let varying = match p.ty.detail {
                Some(Detail::Varying) => true,
                Some(Detail::Uniform) => false,
                None => varying_params.contains(&p.name),
            };
            let ty = match p.ty.array {
                Some(Some(n)) => Ty { base: p.ty.base, len: Some(n) },
                Some(None) => {
                    l.errors.push(Diagnostic::new(p.span, format!("shader parameter '{}' needs an array length", p.name)));
                    Ty { base: p.ty.base, len: Some(1) }
                }
                None => Ty::of(p.ty.base),
            };
            if ty.base == Base::Void {
                l.errors.push(Diagnostic::new(p.span, "a parameter cannot be void"));
            }
            let reg = l.filled_reg(ty, varying && ty.base != Base::String);
            let var = Var { reg, ty, varying, explicit: true, readonly: false, key: (p.span, p.name.clone()) };
            l.code.push(Vec::new());
            if let Some(d) = &p.default {
                let _ = l.assign_init(&var, d);
            }
            let default = l.code.pop().unwrap_or_default();
            l.bind(&p.name, var);
            params.push(ParamInfo { name: p.name.clone(), reg, ty, varying, output: p.output, default });
        }
        l.fns.push(FnCtx { name: def.name.clone(), ret: None, loops_at_entry: 0, diverged: false });
        l.block(&def.body);
        if !l.errors.is_empty() {
            l.errors.sort_by_key(|d| (d.span.file, d.span.line, d.span.col));
            l.errors.dedup();
            return Err(l.errors);
        }
        if l.marked {
            varying_vars = l.varying_vars;
            continue;
        }
        let mut code = l.code.pop().unwrap_or_default();
        let keep: HashSet<Reg> = l.globals.iter().map(|g| g.1).chain(params.iter().map(|p| p.reg)).collect();
        crate::opt::propagate_copies(&mut code, &params, &mut l.regs, &keep);
        crate::opt::remove_dead(&mut code, &mut params, &keep);
        let parametric = reads_parametrisation(&l.globals, &code, &params);
        return Ok(Compiled { kind: def.kind, name: def.name.clone(), regs: l.regs, params, globals: l.globals, code, parametric });
    }
    Err(vec![Diagnostic::new(def.span, "internal error: uniform inference did not settle")])
}

fn is_lvalue(e: &Expr) -> bool {
    matches!(e.kind, ExprKind::Var(_) | ExprKind::Index(..))
}

impl<'p> Lower<'p> {
    fn reg(&mut self, ty: Ty, varying: bool) -> Reg {
        self.regs.push(RegInfo { ty, varying, var: false, zero: false });
        (self.regs.len() - 1) as Reg
    }

    /// A register for named storage (see [`RegInfo::var`]).
    fn var_reg(&mut self, ty: Ty, varying: bool) -> Reg {
        self.regs.push(RegInfo { ty, varying, var: true, zero: true });
        (self.regs.len() - 1) as Reg
    }

    /// Named storage the VM fills before running (globals, parameters).
    fn filled_reg(&mut self, ty: Ty, varying: bool) -> Reg {
        self.regs.push(RegInfo { ty, varying, var: true, zero: false });
        (self.regs.len() - 1) as Reg
    }

    fn emit(&mut self, i: Inst) {
        if let Some(c) = self.code.last_mut() {
            c.push(Node::Inst(i));
        }
    }

    fn node(&mut self, n: Node) {
        if let Some(c) = self.code.last_mut() {
            c.push(n);
        }
    }

    fn err<T>(&mut self, span: Span, msg: impl Into<String>) -> R<T> {
        self.errors.push(Diagnostic::new(span, msg));
        Err(())
    }

    fn bind(&mut self, name: &str, var: Var) {
        if let Some(Scope::Vars(v)) = self.scopes.last_mut() {
            v.push((name.to_string(), var));
        } else {
            self.scopes.push(Scope::Vars(vec![(name.to_string(), var)]));
        }
    }

    fn lookup(&mut self, name: &str) -> Option<Var> {
        for s in self.scopes.iter().rev() {
            match s {
                Scope::Vars(v) => {
                    if let Some((_, var)) = v.iter().rev().find(|(n, _)| n == name) {
                        return Some(var.clone());
                    }
                }
                Scope::Floor => break,
                Scope::Func(..) => {}
            }
        }
        // Top-level scope: the shader's parameters.
        if let Some(Scope::Vars(v)) = self.scopes.first() {
            if let Some((_, var)) = v.iter().rev().find(|(n, _)| n == name) {
                return Some(var.clone());
            }
        }
        self.global(name)
    }

    /// A variable of an outer scope, for `extern`.
    fn lookup_outer(&mut self, name: &str) -> Option<Var> {
        let mut floors = 0;
        for s in self.scopes.iter().rev() {
            match s {
                Scope::Floor => floors += 1,
                Scope::Vars(v) if floors > 0 => {
                    if let Some((_, var)) = v.iter().rev().find(|(n, _)| n == name) {
                        return Some(var.clone());
                    }
                }
                _ => {}
            }
        }
        self.global(name)
    }

    fn global(&mut self, name: &str) -> Option<Var> {
        let (gname, ty, varying) = *GLOBALS.iter().find(|g| g.0 == name)?;
        let reg = match self.globals.iter().find(|g| g.0 == gname) {
            Some(g) => g.1,
            None => {
                let r = self.filled_reg(ty, varying);
                self.globals.push((gname, r));
                r
            }
        };
        Some(Var { reg, ty, varying, explicit: true, readonly: false, key: (Span::default(), gname.to_string()) })
    }

    fn mark_varying(&mut self, key: &(Span, String)) {
        if self.varying_vars.insert(key.clone()) {
            self.marked = true;
        }
    }

    fn in_varying_ctl(&self) -> bool {
        self.ctl > 0 || self.fns.last().is_some_and(|f| f.diverged) || self.loops.iter().any(|l| l.diverged)
    }

    fn constant(&mut self, vals: &[f32]) -> Val {
        let ty = match vals.len() {
            1 => Ty::FLOAT,
            3 => Ty::POINT,
            16 => Ty::MATRIX,
            n => Ty { base: Base::Float, len: Some(n) },
        };
        let dst = self.reg(ty, false);
        let vals: Arc<[f32]> = vals.into();
        self.consts.insert(dst, vals.clone());
        self.emit(Inst::Const { dst, vals });
        Val { reg: dst, ty, varying: false }
    }

    fn string_const(&mut self, s: &str) -> Val {
        let dst = self.reg(Ty::STRING, false);
        let s: Arc<str> = s.into();
        self.strconsts.insert(dst, s.clone());
        self.emit(Inst::ConstStr { dst, s });
        Val { reg: dst, ty: Ty::STRING, varying: false }
    }

    // ---- statements ----

    fn block(&mut self, stmts: &'p [Stmt]) {
        let depth = self.scopes.len();
        self.scopes.push(Scope::Vars(Vec::new()));
        for s in stmts {
            self.stmt(s);
        }
        self.scopes.truncate(depth);
    }

    fn sub(&mut self, f: impl FnOnce(&mut Self)) -> Vec<Node> {
        self.code.push(Vec::new());
        f(self);
        self.code.pop().unwrap_or_default()
    }

    fn stmt(&mut self, s: &'p Stmt) {
        match s {
            Stmt::Decl { ty, vars, external } => {
                for v in vars {
                    if *external {
                        match self.lookup_outer(&v.name) {
                            Some(var) => self.bind(&v.name, var),
                            None => {
                                let _: R<()> = self.err(v.span, format!("extern variable '{}' is not defined in an enclosing scope", v.name));
                            }
                        }
                        continue;
                    }
                    let _ = self.declare(ty, v);
                }
            }
            Stmt::Expr(e) => {
                let _ = self.expr(e, None);
            }
            Stmt::Block(b) => self.block(b),
            Stmt::If { cond, then, otherwise } => {
                let Ok(c) = self.cond(cond) else { return };
                if c.varying {
                    self.ctl += 1;
                }
                let t = self.sub(|l| l.scoped_stmt(then));
                let o = match otherwise {
                    Some(o) => self.sub(|l| l.scoped_stmt(o)),
                    None => Vec::new(),
                };
                if c.varying {
                    self.ctl -= 1;
                }
                self.node(Node::If { cond: c.reg, then: t, otherwise: o });
            }
            Stmt::Loop { init, cond, step, body, span: _ } => {
                let depth = self.scopes.len();
                self.scopes.push(Scope::Vars(Vec::new()));
                if let Some(i) = init {
                    self.stmt(i);
                }
                self.loops.push(LoopCtx { ctl_at_entry: self.ctl, diverged: false, assigned: Vec::new() });
                let mut cond_reg = None;
                let mut varying = false;
                let cond_code = self.sub(|l| {
                    if let Some(c) = cond {
                        if let Ok(v) = l.cond(c) {
                            cond_reg = Some(v.reg);
                            varying = v.varying;
                        }
                    }
                });
                if varying {
                    self.ctl += 1;
                }
                let b = self.sub(|l| l.scoped_stmt(body));
                let st = self.sub(|l| {
                    if let Some(e) = step {
                        let _ = l.expr(e, None);
                    }
                });
                if varying {
                    self.ctl -= 1;
                }
                if let Some(lp) = self.loops.pop() {
                    if lp.diverged || varying {
                        for k in lp.assigned {
                            if !self.varying_vars.contains(&k) && self.is_inferred(&k) {
                                self.mark_varying(&k);
                            }
                        }
                    }
                }
                self.scopes.truncate(depth);
                self.node(Node::Loop { cond_code, cond: cond_reg, body: b, step: st });
            }
            Stmt::Break(n, span) | Stmt::Continue(n, span) => {
                let is_break = matches!(s, Stmt::Break(..));
                let depth = self.loops.len() - self.fns.last().map_or(0, |f| f.loops_at_entry);
                if *n as usize > depth || *n == 0 {
                    let _: R<()> = self.err(*span, format!("{} {n} outside of {n} loop(s)", if is_break { "break" } else { "continue" }));
                    return;
                }
                let target = self.loops.len() - *n as usize;
                let varying_here = self.ctl > self.loops[target].ctl_at_entry || self.in_varying_ctl();
                if varying_here {
                    for lp in &mut self.loops[target..] {
                        lp.diverged = true;
                    }
                }
                self.node(if is_break { Node::Break(*n) } else { Node::Continue(*n) });
            }
            Stmt::Return(e, span) => {
                let ret = self.fns.last().and_then(|f| f.ret.clone());
                match (e, ret) {
                    (Some(e), Some(var)) => {
                        let _ = self.assign_expr_to(&var, e, *span);
                    }
                    (Some(_), None) if self.fns.len() > 1 => {
                        let _: R<()> = self.err(*span, "a void function cannot return a value");
                    }
                    (Some(e), None) => {
                        // Shaders may `return expr;` in some dialects: evaluate and drop.
                        let _ = self.expr(e, None);
                    }
                    (None, Some(_)) => {
                        let _: R<()> = self.err(*span, "this function must return a value");
                    }
                    (None, None) => {}
                }
                let varying = self.in_varying_ctl();
                if let Some(f) = self.fns.last_mut() {
                    if varying {
                        f.diverged = true;
                    }
                }
                // Loops inside the function are left too.
                let entry = self.fns.last().map_or(0, |f| f.loops_at_entry);
                if varying {
                    for lp in &mut self.loops[entry..] {
                        lp.diverged = true;
                    }
                }
                self.node(Node::Return);
            }
            Stmt::Illuminance { args, body, span } => {
                let _ = self.illuminance(args, body, *span);
            }
            Stmt::Illuminate { args, body, span } => {
                if self.kind != ShaderKind::Light {
                    let _: R<()> = self.err(*span, "illuminate is only allowed in light shaders");
                    return;
                }
                let vals: Vec<Val> = match args.iter().map(|a| self.expr(a, Some(Base::Point))).collect::<R<Vec<_>>>() {
                    Ok(v) => v,
                    Err(()) => return,
                };
                if vals.len() != 1 && vals.len() != 3 {
                    let _: R<()> = self.err(*span, "illuminate takes (position) or (position, axis, angle)");
                    return;
                }
                let Ok(p) = self.coerce(vals[0], Ty::POINT, *span) else { return };
                let (axis, angle) = match self.cone(&vals, 1, *span) {
                    Ok(c) => c,
                    Err(()) => return,
                };
                self.global("L");
                self.global("Ps");
                self.ctl += 1;
                let b = self.sub(|l| l.scoped_stmt(body));
                self.ctl -= 1;
                self.node(Node::Illuminate { p: p.reg, axis, angle, body: b });
            }
            Stmt::Solar { args, body, span } => {
                if self.kind != ShaderKind::Light {
                    let _: R<()> = self.err(*span, "solar is only allowed in light shaders");
                    return;
                }
                let vals: Vec<Val> = match args.iter().map(|a| self.expr(a, Some(Base::Vector))).collect::<R<Vec<_>>>() {
                    Ok(v) => v,
                    Err(()) => return,
                };
                if !vals.is_empty() && vals.len() != 2 {
                    let _: R<()> = self.err(*span, "solar takes () or (axis, angle)");
                    return;
                }
                let (axis, angle) = match self.cone(&vals, 0, *span) {
                    Ok(c) => c,
                    Err(()) => return,
                };
                self.global("L");
                self.ctl += 1;
                let b = self.sub(|l| l.scoped_stmt(body));
                self.ctl -= 1;
                self.node(Node::Solar { axis, angle, body: b });
            }
            Stmt::Function(f) => {
                self.scopes.push(Scope::Func(f.name.clone(), f));
            }
            Stmt::Gather { args, body, otherwise, span } => {
                // No ray tracer yet: every ray misses, so the body never
                // runs and the else branch runs once (with a warning).
                for a in args {
                    let _ = self.expr(a, None);
                }
                // The body is still checked.
                let _ = self.sub(|l| l.scoped_stmt(body));
                let p = self.lookup("P").map(|v| v.reg);
                if let Some(p) = p {
                    let dst = self.reg(Ty::COLOR, true);
                    self.emit(Inst::Call { f: Bi::Trace, dst: Some(dst), args: vec![p, p].into() });
                }
                if let Some(o) = otherwise {
                    self.scoped_stmt(o);
                }
                let _ = span;
            }
        }
    }

    fn is_inferred(&self, key: &(Span, String)) -> bool {
        key.0 != Span::default()
    }

    fn scoped_stmt(&mut self, s: &'p Stmt) {
        let depth = self.scopes.len();
        self.scopes.push(Scope::Vars(Vec::new()));
        self.stmt(s);
        self.scopes.truncate(depth);
    }

    fn cone(&mut self, vals: &[Val], at: usize, span: Span) -> R<(Option<Reg>, Option<Reg>)> {
        if vals.len() < at + 2 {
            return Ok((None, None));
        }
        let axis = self.coerce(vals[at], Ty::VECTOR, span)?;
        let angle = self.coerce(vals[at + 1], Ty::FLOAT, span)?;
        Ok((Some(axis.reg), Some(angle.reg)))
    }

    fn illuminance(&mut self, args: &'p [Expr], body: &'p Stmt, span: Span) -> R<()> {
        if self.kind == ShaderKind::Light {
            return self.err(span, "illuminance is not allowed in light shaders");
        }
        let mut vals = Vec::new();
        for (i, a) in args.iter().enumerate() {
            let exp = if i == 0 { None } else { Some(Base::Point) };
            vals.push(self.expr(a, exp)?);
        }
        let category = if vals.first().is_some_and(|v| v.ty == Ty::STRING) { Some(vals.remove(0).reg) } else { None };
        if vals.len() != 1 && vals.len() != 3 {
            return self.err(span, "illuminance takes ([category,] position [, axis, angle])");
        }
        let p = self.coerce(vals[0], Ty::POINT, span)?;
        let (axis, angle) = self.cone(&vals, 1, span)?;
        self.global("L");
        self.global("Cl");
        self.global("Ol");
        self.ctl += 1;
        let b = self.sub(|l| l.scoped_stmt(body));
        self.ctl -= 1;
        self.node(Node::Illuminance { category, p: p.reg, axis, angle, body: b });
        Ok(())
    }

    fn declare(&mut self, ts: &TypeSpec, v: &'p VarDecl) -> R<()> {
        if ts.base == Base::Void {
            return self.err(v.span, format!("variable '{}' cannot be void", v.name));
        }
        let ty = Ty { base: ts.base, len: v.array };
        let key = (v.span, v.name.clone());
        let (varying, explicit) = match ts.detail {
            Some(Detail::Uniform) => (false, true),
            Some(Detail::Varying) => (ts.base != Base::String, true),
            None => (ts.base != Base::String && self.varying_vars.contains(&key), false),
        };
        let reg = self.var_reg(ty, varying);
        let var = Var { reg, ty, varying, explicit, readonly: false, key };
        if let Some(init) = &v.init {
            self.assign_init(&var, init)?;
        }
        self.bind(&v.name, var);
        Ok(())
    }

    fn assign_init(&mut self, var: &Var, init: &'p Expr) -> R<()> {
        if let (Some(n), ExprKind::Tuple(items) | ExprKind::ArrayLit(items)) = (var.ty.len, &init.kind) {
            if items.len() != n {
                return self.err(init.span, format!("{} values for an array of {n}", items.len()));
            }
            {
                for (k, it) in items.iter().enumerate() {
                    let val = self.expr(it, Some(var.ty.base))?;
                    let val = self.coerce(val, Ty::of(var.ty.base), it.span)?;
                    let idx = self.constant(&[k as f32]);
                    self.check_store(var, val, it.span)?;
                    self.emit(Inst::SetElem { arr: var.reg, idx: idx.reg, src: val.reg });
                }
                return Ok(());
            }
        }
        self.assign_expr_to(var, init, init.span).map(|_| ())
    }

    fn assign_expr_to(&mut self, var: &Var, e: &'p Expr, span: Span) -> R<Val> {
        let val = self.expr(e, Some(var.ty.base))?;
        self.store(var, val, span)
    }

    fn check_store(&mut self, var: &Var, val: Val, span: Span) -> R<()> {
        if var.readonly {
            return self.err(span, format!("cannot assign to '{}': it is not an output parameter", var.key.1));
        }
        for lp in &mut self.loops {
            lp.assigned.push(var.key.clone());
        }
        if !var.varying {
            let varying_ctl = self.ctl > 0 || self.fns.last().is_some_and(|f| f.diverged);
            if var.explicit {
                if val.varying {
                    return self.err(span, format!("cannot assign a varying value to uniform variable '{}'", var.key.1));
                }
                if varying_ctl && var.ty.base != Base::String {
                    return self.err(span, format!("cannot assign to uniform variable '{}' under varying control flow", var.key.1));
                }
            } else if val.varying || varying_ctl || self.loops.iter().any(|l| l.diverged) {
                self.mark_varying(&var.key);
            }
        }
        Ok(())
    }

    fn store(&mut self, var: &Var, val: Val, span: Span) -> R<Val> {
        if var.ty.len.is_some() && val.ty != var.ty {
            return self.err(span, format!("cannot assign {} to {}", val.ty, var.ty));
        }
        let val = self.coerce(val, var.ty, span)?;
        self.check_store(var, val, span)?;
        self.emit(Inst::Move { dst: var.reg, src: val.reg });
        Ok(Val { reg: var.reg, ty: var.ty, varying: var.varying })
    }

    fn cond(&mut self, e: &'p Expr) -> R<Val> {
        let v = self.expr(e, Some(Base::Float))?;
        if v.ty != Ty::FLOAT {
            return self.err(e.span, format!("a condition must be a float or a comparison, not {}", v.ty));
        }
        Ok(v)
    }

    // ---- expressions ----

    /// Converts `v` to `to`: float widens to anything numeric, triples
    /// convert among themselves, same types pass.
    fn coerce(&mut self, v: Val, to: Ty, span: Span) -> R<Val> {
        if v.ty == to {
            return Ok(v);
        }
        if v.ty.len.is_none() && to.len.is_none() {
            let (a, b) = (v.ty.base, to.base);
            if a.is_triple() && b.is_triple() {
                return Ok(Val { reg: v.reg, ty: to, varying: v.varying });
            }
            if a == Base::Float && b.is_triple() {
                if let Some(c) = self.consts.get(&v.reg).cloned() {
                    let k = self.constant(&[c[0]; 3]);
                    return Ok(Val { reg: k.reg, ty: to, varying: false });
                }
                let dst = self.reg(to, v.varying);
                self.emit(Inst::Move { dst, src: v.reg });
                return Ok(Val { reg: dst, ty: to, varying: v.varying });
            }
            if a == Base::Float && b == Base::Matrix {
                let dst = self.reg(to, v.varying);
                self.emit(Inst::Un { op: Un::FloatToMatrix, dst, a: v.reg });
                return Ok(Val { reg: dst, ty: to, varying: v.varying });
            }
        }
        self.err(span, format!("cannot convert {} to {}", v.ty, to))
    }

    fn expr(&mut self, e: &'p Expr, expected: Option<Base>) -> R<Val> {
        let span = e.span;
        match &e.kind {
            ExprKind::Num(v) => Ok(self.constant(&[*v])),
            ExprKind::Str(s) => Ok(self.string_const(s)),
            ExprKind::Var(n) => match self.lookup(n) {
                Some(v) => Ok(Val { reg: v.reg, ty: v.ty, varying: v.varying }),
                None => self.err(span, format!("unknown variable '{n}'")),
            },
            ExprKind::Index(a, i) => {
                let arr = self.expr(a, None)?;
                if arr.ty.len.is_none() {
                    return self.err(span, format!("cannot index a {}", arr.ty));
                }
                let idx = self.expr(i, Some(Base::Float))?;
                if idx.ty != Ty::FLOAT {
                    return self.err(i.span, "an array index must be a float");
                }
                let ty = Ty::of(arr.ty.base);
                let varying = arr.varying || idx.varying;
                let dst = self.reg(ty, varying && ty.base != Base::String);
                self.emit(Inst::Elem { dst, arr: arr.reg, idx: idx.reg });
                Ok(Val { reg: dst, ty, varying })
            }
            ExprKind::Tuple(items) => {
                let mut regs = Vec::new();
                let mut varying = false;
                let mut consts = Vec::new();
                for it in items {
                    let v = self.expr(it, Some(Base::Float))?;
                    let v = self.coerce(v, Ty::FLOAT, it.span)?;
                    varying |= v.varying;
                    if let Some(c) = self.consts.get(&v.reg) {
                        consts.push(c[0]);
                    }
                    regs.push(v.reg);
                }
                let ty = if items.len() == 16 {
                    Ty::MATRIX
                } else {
                    match expected {
                        Some(b) if b.is_triple() => Ty::of(b),
                        _ => Ty::POINT,
                    }
                };
                if consts.len() == items.len() {
                    let c = self.constant(&consts);
                    return Ok(Val { reg: c.reg, ty, varying: false });
                }
                let dst = self.reg(ty, varying);
                let f = if items.len() == 16 { Bi::Make16 } else { Bi::Make3 };
                self.emit(Inst::Call { f, dst: Some(dst), args: regs.into() });
                Ok(Val { reg: dst, ty, varying })
            }
            ExprKind::Unary(op, a) => {
                let v = self.expr(a, expected)?;
                let (op, ty) = match op {
                    UnOp::Neg => {
                        if v.ty.len.is_some() || v.ty.base == Base::String {
                            return self.err(span, format!("cannot negate a {}", v.ty));
                        }
                        if let Some(c) = self.consts.get(&v.reg).cloned() {
                            let neg: Vec<f32> = c.iter().map(|x| -x).collect();
                            let k = self.constant(&neg);
                            return Ok(Val { reg: k.reg, ty: v.ty, varying: false });
                        }
                        (Un::Neg, v.ty)
                    }
                    UnOp::Not => {
                        if v.ty != Ty::FLOAT {
                            return self.err(span, format!("'!' needs a comparison, not {}", v.ty));
                        }
                        (Un::Not, Ty::FLOAT)
                    }
                };
                let dst = self.reg(ty, v.varying);
                self.emit(Inst::Un { op, dst, a: v.reg });
                Ok(Val { reg: dst, ty, varying: v.varying })
            }
            ExprKind::Binary(op, a, b) => {
                let ea = match op {
                    BinOp::And | BinOp::Or => Some(Base::Float),
                    _ => expected,
                };
                let va = self.expr(a, ea)?;
                let eb = if va.ty.base.is_triple() { Some(va.ty.base) } else { ea };
                let vb = self.expr(b, eb)?;
                self.binary(*op, va, vb, span)
            }
            ExprKind::Assign(op, lhs, rhs) => self.assign(*op, lhs, rhs, span),
            ExprKind::Ternary(c, a, b) => {
                let c = self.cond(c)?;
                let va = self.expr(a, expected)?;
                let vb = self.expr(b, expected.or(Some(va.ty.base)))?;
                let ty = if va.ty == vb.ty {
                    va.ty
                } else if va.ty == Ty::FLOAT {
                    vb.ty
                } else {
                    va.ty
                };
                let va = self.coerce(va, ty, span)?;
                let vb = self.coerce(vb, ty, span)?;
                let varying = c.varying || va.varying || vb.varying;
                let dst = self.reg(ty, varying && ty.base != Base::String);
                self.emit(Inst::Select { dst, c: c.reg, a: va.reg, b: vb.reg });
                Ok(Val { reg: dst, ty, varying })
            }
            ExprKind::Cast(base, space, inner) => self.cast(*base, space.as_deref(), inner, span),
            ExprKind::ArrayLit(_) => self.err(span, "an array value {...} is only allowed to initialise an array"),
            ExprKind::Call(name, args) => self.call(name, args, span, expected),
        }
    }

    fn cast(&mut self, base: Base, space: Option<&str>, inner: &'p Expr, span: Span) -> R<Val> {
        let v = self.expr(inner, Some(base))?;
        match (base, space) {
            (_, None) => {
                if v.ty.base.is_triple() && base == Base::Float {
                    return self.err(span, format!("cannot convert {} to float", v.ty));
                }
                self.coerce(v, Ty::of(base), span)
            }
            (Base::Matrix, Some(s)) => {
                let sp = self.string_const(s);
                let v = if v.ty == Ty::FLOAT { self.coerce(v, Ty::MATRIX, span)? } else { v };
                if v.ty != Ty::MATRIX {
                    return self.err(span, format!("cannot make a matrix from {}", v.ty));
                }
                let dst = self.reg(Ty::MATRIX, v.varying);
                self.emit(Inst::Call { f: Bi::MatrixFrom, dst: Some(dst), args: vec![sp.reg, v.reg].into() });
                Ok(Val { reg: dst, ty: Ty::MATRIX, varying: v.varying })
            }
            (b, Some(s)) if b.is_triple() => {
                let ty = Ty::of(b);
                let v = self.coerce(v, ty, span)?;
                let sp = self.string_const(s);
                let f = match b {
                    Base::Color => {
                        if !crate::builtins::color::is_space(s) {
                            return self.err(span, format!("unknown color space \"{s}\""));
                        }
                        Bi::ColorFrom
                    }
                    Base::Point => Bi::Transform(builtins::XfKind::Point, builtins::XfForm::FromSpace),
                    Base::Vector => Bi::Transform(builtins::XfKind::Vector, builtins::XfForm::FromSpace),
                    _ => Bi::Transform(builtins::XfKind::Normal, builtins::XfForm::FromSpace),
                };
                let dst = self.reg(ty, v.varying);
                self.emit(Inst::Call { f, dst: Some(dst), args: vec![sp.reg, v.reg].into() });
                Ok(Val { reg: dst, ty, varying: v.varying })
            }
            (b, Some(_)) => self.err(span, format!("a {} has no space", b.name())),
        }
    }

    fn binary(&mut self, op: BinOp, a: Val, b: Val, span: Span) -> R<Val> {
        let (ta, tb) = (a.ty, b.ty);
        if ta.len.is_some() || tb.len.is_some() {
            return self.err(span, format!("operator {op:?} cannot take arrays ({ta}, {tb})"));
        }
        let varying = a.varying || b.varying;
        let num = |t: Ty| t.base != Base::String && t.base != Base::Void;
        let (iop, ty, a, b) = match op {
            BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div => {
                if !num(ta) || !num(tb) {
                    return self.err(span, format!("cannot apply {} to {ta} and {tb}", op_name(op)));
                }
                if ta.base == Base::Matrix || tb.base == Base::Matrix {
                    return self.matrix_op(op, a, b, span);
                }
                let ty = if ta.base.is_triple() { ta } else { tb };
                let ty = if op == BinOp::Sub && ta == Ty::POINT && tb == Ty::POINT { Ty::VECTOR } else { ty };
                let iop = match op {
                    BinOp::Add => Bin::Add,
                    BinOp::Sub => Bin::Sub,
                    BinOp::Mul => Bin::Mul,
                    _ => Bin::Div,
                };
                (iop, ty, a, b)
            }
            BinOp::Dot | BinOp::Cross => {
                if !ta.base.is_triple() || !tb.base.is_triple() {
                    return self.err(span, format!("cannot apply {} to {ta} and {tb}", op_name(op)));
                }
                if op == BinOp::Dot {
                    (Bin::Dot, Ty::FLOAT, a, b)
                } else {
                    (Bin::Cross, Ty::VECTOR, a, b)
                }
            }
            BinOp::Eq | BinOp::Ne => {
                if ta.base == Base::String || tb.base == Base::String {
                    if ta != tb {
                        return self.err(span, format!("cannot compare {ta} and {tb}"));
                    }
                    (if op == BinOp::Eq { Bin::StrEq } else { Bin::StrNe }, Ty::FLOAT, a, b)
                } else {
                    if (ta.base.comps() != tb.base.comps()) && ta != Ty::FLOAT && tb != Ty::FLOAT {
                        return self.err(span, format!("cannot compare {ta} and {tb}"));
                    }
                    (if op == BinOp::Eq { Bin::Eq } else { Bin::Ne }, Ty::FLOAT, a, b)
                }
            }
            BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge => {
                if ta != Ty::FLOAT || tb != Ty::FLOAT {
                    return self.err(span, format!("cannot compare {ta} and {tb} with {}", op_name(op)));
                }
                let iop = match op {
                    BinOp::Lt => Bin::Lt,
                    BinOp::Le => Bin::Le,
                    BinOp::Gt => Bin::Gt,
                    _ => Bin::Ge,
                };
                (iop, Ty::FLOAT, a, b)
            }
            BinOp::And | BinOp::Or => {
                if ta != Ty::FLOAT || tb != Ty::FLOAT {
                    return self.err(span, format!("{} needs comparisons, not {ta} and {tb}", op_name(op)));
                }
                (if op == BinOp::And { Bin::And } else { Bin::Or }, Ty::FLOAT, a, b)
            }
        };
        if let (Some(ca), Some(cb)) = (self.consts.get(&a.reg).cloned(), self.consts.get(&b.reg).cloned()) {
            if let Some(v) = crate::opt::fold(iop, &ca, &cb) {
                let k = self.constant(&v);
                return Ok(Val { reg: k.reg, ty, varying: false });
            }
        }
        let dst = self.reg(ty, varying);
        self.emit(Inst::Bin { op: iop, dst, a: a.reg, b: b.reg });
        Ok(Val { reg: dst, ty, varying })
    }

    fn matrix_op(&mut self, op: BinOp, a: Val, b: Val, span: Span) -> R<Val> {
        let varying = a.varying || b.varying;
        let (ta, tb) = (a.ty.base, b.ty.base);
        match (op, ta, tb) {
            (BinOp::Mul, Base::Matrix, Base::Matrix) => {
                let dst = self.reg(Ty::MATRIX, varying);
                self.emit(Inst::Bin { op: Bin::MatMul, dst, a: a.reg, b: b.reg });
                Ok(Val { reg: dst, ty: Ty::MATRIX, varying })
            }
            (BinOp::Div, Base::Matrix, Base::Matrix) | (BinOp::Div, Base::Float, Base::Matrix) => {
                let inv = self.reg(Ty::MATRIX, b.varying);
                self.emit(Inst::Un { op: Un::Inverse, dst: inv, a: b.reg });
                let am = self.coerce(a, Ty::MATRIX, span)?;
                let dst = self.reg(Ty::MATRIX, varying);
                self.emit(Inst::Bin { op: Bin::MatMul, dst, a: am.reg, b: inv });
                Ok(Val { reg: dst, ty: Ty::MATRIX, varying })
            }
            (BinOp::Mul | BinOp::Div | BinOp::Add | BinOp::Sub, _, _)
                if (ta == Base::Float || ta == Base::Matrix) && (tb == Base::Float || tb == Base::Matrix) =>
            {
                let iop = match op {
                    BinOp::Mul => Bin::Mul,
                    BinOp::Div => Bin::Div,
                    BinOp::Add => Bin::Add,
                    _ => Bin::Sub,
                };
                let dst = self.reg(Ty::MATRIX, varying);
                self.emit(Inst::Bin { op: iop, dst, a: a.reg, b: b.reg });
                Ok(Val { reg: dst, ty: Ty::MATRIX, varying })
            }
            _ => self.err(span, format!("cannot apply {} to {} and {}", op_name(op), a.ty, b.ty)),
        }
    }

    fn lvalue(&mut self, e: &'p Expr) -> R<(Var, Option<Val>)> {
        match &e.kind {
            ExprKind::Var(n) => match self.lookup(n) {
                Some(v) => Ok((v, None)),
                None => self.err(e.span, format!("unknown variable '{n}'")),
            },
            ExprKind::Index(a, i) => {
                let ExprKind::Var(n) = &a.kind else {
                    return self.err(e.span, "only array variables can be indexed in an assignment");
                };
                let Some(v) = self.lookup(n) else {
                    return self.err(e.span, format!("unknown variable '{n}'"));
                };
                if v.ty.len.is_none() {
                    return self.err(e.span, format!("cannot index a {}", v.ty));
                }
                let idx = self.expr(i, Some(Base::Float))?;
                if idx.ty != Ty::FLOAT {
                    return self.err(i.span, "an array index must be a float");
                }
                Ok((v, Some(idx)))
            }
            _ => self.err(e.span, "the left side of an assignment must be a variable"),
        }
    }

    fn assign(&mut self, op: Option<BinOp>, lhs: &'p Expr, rhs: &'p Expr, span: Span) -> R<Val> {
        let (var, idx) = self.lvalue(lhs)?;
        let elem_ty = if idx.is_some() { Ty::of(var.ty.base) } else { var.ty };
        let mut val = self.expr(rhs, Some(elem_ty.base))?;
        if let Some(op) = op {
            let cur = match idx {
                Some(i) => {
                    let dst = self.reg(elem_ty, var.varying || i.varying);
                    self.emit(Inst::Elem { dst, arr: var.reg, idx: i.reg });
                    Val { reg: dst, ty: elem_ty, varying: var.varying || i.varying }
                }
                None => Val { reg: var.reg, ty: var.ty, varying: var.varying },
            };
            val = self.binary(op, cur, val, span)?;
        }
        match idx {
            None => self.store(&var, val, span),
            Some(i) => {
                let val = self.coerce(val, elem_ty, span)?;
                if i.varying && !var.varying {
                    if var.explicit {
                        return self.err(span, format!("cannot index uniform array '{}' with a varying index in an assignment", var.key.1));
                    }
                    self.mark_varying(&var.key);
                }
                self.check_store(&var, val, span)?;
                self.emit(Inst::SetElem { arr: var.reg, idx: i.reg, src: val.reg });
                Ok(val)
            }
        }
    }

    fn find_function(&self, name: &str, args: &[ArgInfo], expected: Option<Base>) -> Option<&'p Function> {
        let mut cands: Vec<&'p Function> = Vec::new();
        for s in self.scopes.iter().rev() {
            if let Scope::Func(n, f) = s {
                if n == name {
                    cands.push(f);
                }
            }
        }
        cands.extend(self.prog.functions.iter().filter(|f| f.name == name));
        let fits = |f: &Function, exact: bool| {
            f.params.len() == args.len()
                && f.params.iter().zip(args).all(|(p, a)| {
                    let pt = Ty { base: p.ty.base, len: p.ty.array.map(|l| l.unwrap_or(a.ty.len.unwrap_or(0))) };
                    if exact {
                        pt == a.ty || (pt.base.is_triple() && a.ty.base.is_triple() && pt.len == a.ty.len)
                    } else {
                        pt == a.ty
                            || (pt.len.is_none() && a.ty.len.is_none() && (a.ty.base == Base::Float || (pt.base.is_triple() && a.ty.base.is_triple())) && pt.base != Base::String)
                    }
                })
        };
        let by_ret = |v: Vec<&'p Function>| -> Option<&'p Function> {
            if let Some(e) = expected {
                if let Some(f) = v.iter().find(|f| f.ret.base == e) {
                    return Some(f);
                }
            }
            v.first().copied()
        };
        let exact: Vec<_> = cands.iter().copied().filter(|f| fits(f, true)).collect();
        if !exact.is_empty() {
            return by_ret(exact);
        }
        by_ret(cands.into_iter().filter(|f| fits(f, false)).collect())
    }

    fn call(&mut self, name: &str, args: &'p [Expr], span: Span, expected: Option<Base>) -> R<Val> {
        // Texture channel: texture("map"[1], ...).
        let mut channel = None;
        let mut arg_exprs: Vec<&'p Expr> = args.iter().collect();
        if matches!(name, "texture" | "environment" | "shadow") {
            if let Some(ExprKind::Index(base, idx)) = args.first().map(|a| &a.kind) {
                channel = Some(self.expr(idx, Some(Base::Float))?);
                arg_exprs[0] = base;
            }
        }
        // min/max with more than two arguments fold left.
        if (name == "min" || name == "max") && args.len() > 2 {
            let mut acc = self.expr(&args[0], expected)?;
            for a in &args[1..] {
                let v = self.expr(a, expected)?;
                acc = self.builtin_call(name, vec![acc, v], &[], span, expected, None)?;
            }
            return Ok(acc);
        }
        let mut vals = Vec::with_capacity(args.len());
        let mut infos = Vec::with_capacity(args.len());
        for (i, a) in arg_exprs.iter().enumerate() {
            // Numbers and tuples in argument position follow the
            // function's conventions: points for geometric functions.
            let exp = if matches!(a.kind, ExprKind::Tuple(_)) { Some(Base::Point) } else { None };
            let _ = i;
            let v = self.expr(a, exp)?;
            vals.push(v);
            infos.push(ArgInfo { ty: v.ty, lvalue: is_lvalue(a) });
        }
        if let Some(f) = self.find_function(name, &infos, expected) {
            return self.inline(f, &arg_exprs, vals, span);
        }
        self.builtin_call(name, vals, &arg_exprs, span, expected, channel)
    }

    fn builtin_call(
        &mut self,
        name: &str,
        vals: Vec<Val>,
        exprs: &[&'p Expr],
        span: Span,
        expected: Option<Base>,
        channel: Option<Val>,
    ) -> R<Val> {
        let infos: Vec<ArgInfo> = vals
            .iter()
            .enumerate()
            .map(|(i, v)| ArgInfo { ty: v.ty, lvalue: exprs.get(i).is_some_and(|e| is_lvalue(e)) })
            .collect();
        let res = match builtins::resolve(name, &infos, expected) {
            Ok(Some(r)) => r,
            Ok(None) => return self.err(span, format!("unknown function '{name}'")),
            Err(m) => return self.err(span, m),
        };
        let mut regs = Vec::with_capacity(vals.len() + 1);
        let mut varying = false;
        let mut outs: Vec<(usize, Reg)> = Vec::new();
        for (i, v) in vals.iter().enumerate() {
            if res.outs.contains(&i) {
                // Outputs go to a temporary of the variable's detail, then
                // through a masked move into the variable.
                let (var, idx) = self.lvalue(exprs[i])?;
                if idx.is_some() {
                    return self.err(exprs[i].span, format!("an output argument of {name}() must be a plain variable"));
                }
                let t = self.var_reg(var.ty, var.varying);
                self.emit(Inst::Move { dst: t, src: var.reg });
                outs.push((i, t));
                regs.push(t);
                continue;
            }
            let v = match res.args.get(i).copied().flatten() {
                Some(t) => self.coerce(*v, t, span)?,
                None => *v,
            };
            varying |= v.varying;
            regs.push(v.reg);
        }
        if let Some(c) = channel {
            regs.insert(1, c.reg);
        } else if matches!(res.f, Bi::Texture { .. } | Bi::Environment { .. } | Bi::Shadow) {
            let z = self.constant(&[0.0]);
            regs.insert(1, z.reg);
        }
        // Functions whose value depends on the grid point even with
        // uniform arguments.
        varying |= matches!(
            res.f,
            Bi::Du
                | Bi::Dv
                | Bi::Deriv
                | Bi::Area
                | Bi::CalculateNormal
                | Bi::Random(_)
                | Bi::Ambient
                | Bi::Diffuse
                | Bi::Specular
                | Bi::Phong
                | Bi::SpecularBrdf
                | Bi::Trace
                | Bi::Message(_)
                | Bi::Texture { coords: 0, .. }
                | Bi::Filterstep
        );
        if matches!(res.f, Bi::Du | Bi::Dv | Bi::Deriv | Bi::Area | Bi::CalculateNormal | Bi::Filterstep)
            && !vals.first().is_some_and(|v| v.varying)
        {
            // The derivative of a uniform value is zero: still varying
            // type-wise only when the input is.
            varying = vals.iter().any(|v| v.varying);
        }
        if matches!(res.f, Bi::Message(_)) {
            varying = outs.iter().any(|(_, r)| self.regs[*r as usize].varying);
        }
        let dst = if res.ret.base == Base::Void {
            None
        } else {
            Some(self.reg(res.ret, varying && res.ret.base != Base::String))
        };
        self.emit(Inst::Call { f: res.f, dst, args: regs.into() });
        for (i, t) in outs {
            let (var, _) = self.lvalue(exprs[i])?;
            let tv = Val { reg: t, ty: var.ty, varying: var.varying };
            self.check_store(&var, tv, span)?;
            self.emit(Inst::Move { dst: var.reg, src: t });
        }
        match dst {
            Some(d) => Ok(Val { reg: d, ty: res.ret, varying: varying && res.ret.base != Base::String }),
            None => Ok(Val { reg: 0, ty: Ty::VOID, varying: false }),
        }
    }

    fn inline(&mut self, f: &'p Function, exprs: &[&'p Expr], vals: Vec<Val>, span: Span) -> R<Val> {
        if self.fns.iter().any(|c| c.name == f.name) {
            return self.err(span, format!("recursive call of '{}' (recursion is not supported)", f.name));
        }
        let mut bound = Vec::new();
        for (i, p) in f.params.iter().enumerate() {
            let pty = Ty { base: p.ty.base, len: p.ty.array.map(|l| l.unwrap_or(vals[i].ty.len.unwrap_or(0))) };
            if p.output {
                let (var, idx) = self.lvalue(exprs[i])?;
                if idx.is_some() {
                    return self.err(exprs[i].span, format!("output parameter '{}' needs a plain variable", p.name));
                }
                if var.ty != pty && !(var.ty.base.is_triple() && pty.base.is_triple()) {
                    return self.err(exprs[i].span, format!("output parameter '{}' is {pty}, the argument is {}", p.name, var.ty));
                }
                let mut v = var.clone();
                v.ty = pty;
                bound.push((p.name.clone(), v));
            } else {
                let v = self.coerce(vals[i], pty, exprs[i].span)?;
                let varying = match p.ty.detail {
                    Some(Detail::Uniform) => {
                        if v.varying {
                            return self.err(exprs[i].span, format!("parameter '{}' of {}() is uniform but the argument is varying", p.name, f.name));
                        }
                        false
                    }
                    Some(Detail::Varying) => true,
                    None => v.varying,
                };
                let reg = if varying && !v.varying {
                    let r = self.var_reg(pty, true);
                    self.emit(Inst::Move { dst: r, src: v.reg });
                    r
                } else {
                    v.reg
                };
                let key = (p.span, format!("{}::{}", f.name, p.name));
                bound.push((p.name.clone(), Var { reg, ty: pty, varying, explicit: true, readonly: true, key }));
            }
        }
        let ret = if f.ret.base == Base::Void {
            None
        } else {
            let key = (f.span, format!("{}::return", f.name));
            let (varying, explicit) = match f.ret.detail {
                Some(Detail::Uniform) => (false, true),
                Some(Detail::Varying) => (true, true),
                None => (self.varying_vars.contains(&key) && f.ret.base != Base::String, false),
            };
            let ty = Ty::of(f.ret.base);
            let reg = self.var_reg(ty, varying);
            Some(Var { reg, ty, varying, explicit, readonly: false, key })
        };
        let depth = self.scopes.len();
        self.scopes.push(Scope::Floor);
        self.scopes.push(Scope::Vars(bound));
        let saved_ctl = self.ctl;
        // A function's body is checked at its own control level: the
        // caller's varying control is handled by the masks at run time, but
        // uniform locals of the function are its own.
        let saved_loops = std::mem::take(&mut self.loops);
        self.ctl = 0;
        self.fns.push(FnCtx { name: f.name.clone(), ret: ret.clone(), loops_at_entry: 0, diverged: false });
        let body = self.sub(|l| {
            for s in &f.body {
                l.stmt(s);
            }
        });
        self.loops = saved_loops;
        self.fns.pop();
        self.ctl = saved_ctl;
        self.scopes.truncate(depth);
        self.node(Node::Region(body));
        Ok(match ret {
            Some(v) => Val { reg: v.reg, ty: v.ty, varying: v.varying },
            None => Val { reg: 0, ty: Ty::VOID, varying: false },
        })
    }
}

fn op_name(op: BinOp) -> &'static str {
    match op {
        BinOp::Add => "'+'",
        BinOp::Sub => "'-'",
        BinOp::Mul => "'*'",
        BinOp::Div => "'/'",
        BinOp::Dot => "'.'",
        BinOp::Cross => "'^'",
        BinOp::Eq => "'=='",
        BinOp::Ne => "'!='",
        BinOp::Lt => "'<'",
        BinOp::Le => "'<='",
        BinOp::Gt => "'>'",
        BinOp::Ge => "'>='",
        BinOp::And => "'&&'",
        BinOp::Or => "'||'",
    }
}
