//! The typed IR a shader compiles to, and that the grid VM runs.
//!
//! Values live in numbered registers, each of a fixed [`Ty`] and either
//! uniform (one value per grid) or varying (one per grid point). Every
//! instruction writes a fresh temporary except [`Inst::Move`] and
//! [`Inst::SetElem`], the only writes to named variables; those two honour
//! the run-time mask of varying control flow. Control flow is structured
//! ([`Node`]), so the mask discipline follows the tree.

use std::sync::Arc;

use crate::builtins::Bi;
use crate::types::Ty;

/// A register number.
pub type Reg = u32;

/// A register's type and detail.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RegInfo {
    /// Type.
    pub ty: Ty,
    /// Whether it holds one value per grid point.
    pub varying: bool,
    /// Whether it is named storage (a variable, parameter, global or an
    /// output temporary) that masked writes update in place; such
    /// registers start zeroed. Other temporaries are written whole before
    /// they are read.
    pub var: bool,
    /// Whether it must start zeroed: named storage that is not filled
    /// whole before the shader runs (globals and parameters are).
    pub zero: bool,
}

/// Unary operations.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Un {
    /// Component-wise negation.
    Neg,
    /// Logical not (float 0/1).
    Not,
    /// Float to matrix (`matrix m = 2` is 2 times the identity).
    FloatToMatrix,
    /// Matrix inverse (`1 / m`).
    Inverse,
}

/// Binary operations (float operands broadcast to triples).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bin {
    Add,
    Sub,
    Mul,
    Div,
    Dot,
    Cross,
    Eq,
    Ne,
    Lt,
    Le,
    Gt,
    Ge,
    And,
    Or,
    /// Matrix product.
    MatMul,
    /// String equality.
    StrEq,
    /// String inequality.
    StrNe,
}

/// A straight-line instruction.
#[derive(Clone, Debug, PartialEq)]
pub enum Inst {
    /// `dst = vals` (uniform).
    Const { dst: Reg, vals: Arc<[f32]> },
    /// `dst = s` (uniform string).
    ConstStr { dst: Reg, s: Arc<str> },
    /// `dst = src`, masked; a float source fills every component.
    Move { dst: Reg, src: Reg },
    /// `dst = op a`.
    Un { op: Un, dst: Reg, a: Reg },
    /// `dst = a op b`.
    Bin { op: Bin, dst: Reg, a: Reg, b: Reg },
    /// `dst = c ? a : b` per point.
    Select { dst: Reg, c: Reg, a: Reg, b: Reg },
    /// A built-in function. `args` may include output registers.
    Call { f: Bi, dst: Option<Reg>, args: Arc<[Reg]> },
    /// `dst = arr[idx]`.
    Elem { dst: Reg, arr: Reg, idx: Reg },
    /// `arr[idx] = src`, masked.
    SetElem { arr: Reg, idx: Reg, src: Reg },
}

/// A node of the structured program.
#[derive(Clone, Debug, PartialEq)]
pub enum Node {
    /// An instruction.
    Inst(Inst),
    /// `if (cond) then else otherwise`.
    If { cond: Reg, then: Vec<Node>, otherwise: Vec<Node> },
    /// A loop: `cond_code` computes `cond` before each pass (`None`: forever);
    /// `step` runs after each pass, including continued ones.
    Loop { cond_code: Vec<Node>, cond: Option<Reg>, body: Vec<Node>, step: Vec<Node> },
    /// Leave the `n`-th enclosing loop.
    Break(u32),
    /// Go on with the next pass of the `n`-th enclosing loop.
    Continue(u32),
    /// Leave the enclosing function region (or the shader).
    Return,
    /// An inlined function body: the region `Return` leaves.
    Region(Vec<Node>),
    /// `illuminance`: the body runs once per light with `L` and `Cl` set.
    Illuminance { category: Option<Reg>, p: Reg, axis: Option<Reg>, angle: Option<Reg>, body: Vec<Node> },
    /// `illuminate` (light shaders): the body runs where the cone holds.
    Illuminate { p: Reg, axis: Option<Reg>, angle: Option<Reg>, body: Vec<Node> },
    /// `solar` (light shaders).
    Solar { axis: Option<Reg>, angle: Option<Reg>, body: Vec<Node> },
}

impl Node {
    /// Calls `f` on every instruction in this subtree.
    pub fn visit_insts(nodes: &[Node], f: &mut impl FnMut(&Inst)) {
        for n in nodes {
            match n {
                Node::Inst(i) => f(i),
                Node::If { then, otherwise, .. } => {
                    Node::visit_insts(then, f);
                    Node::visit_insts(otherwise, f);
                }
                Node::Loop { cond_code, body, step, .. } => {
                    Node::visit_insts(cond_code, f);
                    Node::visit_insts(body, f);
                    Node::visit_insts(step, f);
                }
                Node::Region(b)
                | Node::Illuminance { body: b, .. }
                | Node::Illuminate { body: b, .. }
                | Node::Solar { body: b, .. } => Node::visit_insts(b, f),
                Node::Break(_) | Node::Continue(_) | Node::Return => {}
            }
        }
    }
}

/// Reads of registers by an instruction (for dead-code removal).
pub fn inst_reads(i: &Inst, out: &mut Vec<Reg>) {
    match i {
        Inst::Const { .. } | Inst::ConstStr { .. } => {}
        Inst::Move { src, .. } => out.push(*src),
        Inst::Un { a, .. } => out.push(*a),
        Inst::Bin { a, b, .. } => out.extend([*a, *b]),
        Inst::Select { c, a, b, .. } => out.extend([*c, *a, *b]),
        Inst::Call { args, .. } => out.extend(args.iter().copied()),
        Inst::Elem { arr, idx, .. } => out.extend([*arr, *idx]),
        Inst::SetElem { arr, idx, src } => out.extend([*arr, *idx, *src]),
    }
}

/// The register an instruction writes, if it writes a fresh temporary.
pub fn inst_writes(i: &Inst) -> Option<Reg> {
    // (A clone shares the instruction's arrays: this runs while compiling.)
    inst_dst_mut(&mut i.clone()).copied()
}

/// The register an instruction writes, if it writes a fresh temporary,
/// to change it (copy propagation).
pub fn inst_dst_mut(i: &mut Inst) -> Option<&mut Reg> {
    match i {
        Inst::Const { dst, .. }
        | Inst::ConstStr { dst, .. }
        | Inst::Un { dst, .. }
        | Inst::Bin { dst, .. }
        | Inst::Select { dst, .. }
        | Inst::Elem { dst, .. } => Some(dst),
        Inst::Call { dst, .. } => dst.as_mut(),
        Inst::Move { .. } | Inst::SetElem { .. } => None,
    }
}
