//! IR optimisations: constant folding (called while lowering), copy
//! propagation into named variables, and dead-code removal.

use std::collections::{HashMap, HashSet};

use crate::ir::*;
use crate::lower::ParamInfo;

/// Folds `a op b` over constants; `None` when the operation is not folded.
pub fn fold(op: Bin, a: &[f32], b: &[f32]) -> Option<Vec<f32>> {
    let n = a.len().max(b.len());
    if (a.len() != 1 && a.len() != 3) || (b.len() != 1 && b.len() != 3) {
        return None;
    }
    let get = |v: &[f32], i: usize| if v.len() == 1 { v[0] } else { v[i] };
    let f = |x: f32, y: f32| -> Option<f32> {
        Some(match op {
            Bin::Add => x + y,
            Bin::Sub => x - y,
            Bin::Mul => x * y,
            Bin::Div => {
                if y == 0.0 {
                    return None;
                }
                x / y
            }
            _ => return None,
        })
    };
    match op {
        Bin::Add | Bin::Sub | Bin::Mul | Bin::Div => (0..n).map(|i| f(get(a, i), get(b, i))).collect(),
        Bin::Lt | Bin::Le | Bin::Gt | Bin::Ge if n == 1 => {
            let (x, y) = (a[0], b[0]);
            let r = match op {
                Bin::Lt => x < y,
                Bin::Le => x <= y,
                Bin::Gt => x > y,
                _ => x >= y,
            };
            Some(vec![if r { 1.0 } else { 0.0 }])
        }
        _ => None,
    }
}

fn has_effect(i: &Inst) -> bool {
    match i {
        Inst::Call { f, .. } => matches!(
            f,
            crate::builtins::Bi::Printf
                | crate::builtins::Bi::Fresnel
                | crate::builtins::Bi::SetComp
                | crate::builtins::Bi::SetCompN(_)
                | crate::builtins::Bi::SetMatComp
                | crate::builtins::Bi::Message(_)
                | crate::builtins::Bi::TextureInfo
                | crate::builtins::Bi::Trace
        ),
        _ => false,
    }
}

fn reads(nodes: &[Node], out: &mut HashSet<Reg>) {
    let mut v = Vec::new();
    Node::visit_insts(nodes, &mut |i| {
        v.clear();
        inst_reads(i, &mut v);
        out.extend(v.iter().copied());
    });
    reads_of_nodes(nodes, out);
}

fn sweep(nodes: &mut Vec<Node>, live: &HashSet<Reg>, keep: &HashSet<Reg>) -> bool {
    let before = nodes.len();
    let mut changed = false;
    nodes.retain_mut(|n| match n {
        Node::Inst(i) => {
            if has_effect(i) {
                return true;
            }
            match i {
                Inst::Move { dst, .. } | Inst::SetElem { arr: dst, .. } => live.contains(dst) || keep.contains(dst),
                other => inst_writes(other).is_none_or(|d| live.contains(&d) || keep.contains(&d)),
            }
        }
        Node::If { then, otherwise, .. } => {
            changed |= sweep(then, live, keep);
            changed |= sweep(otherwise, live, keep);
            true
        }
        Node::Loop { cond_code, body, step, .. } => {
            changed |= sweep(cond_code, live, keep);
            changed |= sweep(body, live, keep);
            changed |= sweep(step, live, keep);
            true
        }
        Node::Region(b) | Node::Illuminance { body: b, .. } | Node::Illuminate { body: b, .. } | Node::Solar { body: b, .. } => {
            changed |= sweep(b, live, keep);
            true
        }
        _ => true,
    });
    changed || nodes.len() != before
}

/// Removes instructions whose results are never read. `keep` holds the
/// registers visible outside (globals, parameters).
pub fn remove_dead(code: &mut Vec<Node>, params: &mut [ParamInfo], keep: &HashSet<Reg>) {
    loop {
        let mut live = HashSet::new();
        reads(code, &mut live);
        for p in params.iter() {
            reads(&p.default, &mut live);
        }
        let mut changed = sweep(code, &live, keep);
        for p in params.iter_mut() {
            changed |= sweep(&mut p.default, &live, keep);
        }
        if !changed {
            return;
        }
    }
}

/// How often each register is read and written anywhere in `nodes`
/// (a call's arguments count as reads: some are outputs).
fn count_uses(nodes: &[Node], reads: &mut HashMap<Reg, usize>, writes: &mut HashMap<Reg, usize>) {
    let mut one = HashSet::new();
    let mut v = Vec::new();
    let mut visit = |i: &Inst| {
        v.clear();
        inst_reads(i, &mut v);
        for r in &v {
            *reads.entry(*r).or_default() += 1;
        }
        let w = match i {
            Inst::Move { dst, .. } | Inst::SetElem { arr: dst, .. } => Some(*dst),
            other => inst_writes(other),
        };
        if let Some(w) = w {
            *writes.entry(w).or_default() += 1;
        }
    };
    Node::visit_insts(nodes, &mut visit);
    // Registers that control flow reads (conditions, illuminance points).
    reads_of_nodes(nodes, &mut one);
    for r in one {
        *reads.entry(r).or_default() += 1;
    }
}

/// The registers the structured nodes themselves read (not their
/// instructions).
fn reads_of_nodes(nodes: &[Node], out: &mut HashSet<Reg>) {
    for n in nodes {
        match n {
            Node::Inst(_) | Node::Break(_) | Node::Continue(_) | Node::Return => {}
            Node::If { cond, then, otherwise } => {
                out.insert(*cond);
                reads_of_nodes(then, out);
                reads_of_nodes(otherwise, out);
            }
            Node::Loop { cond_code, cond, body, step } => {
                out.extend(cond.iter().copied());
                reads_of_nodes(cond_code, out);
                reads_of_nodes(body, out);
                reads_of_nodes(step, out);
            }
            Node::Region(b) => reads_of_nodes(b, out),
            Node::Illuminance { category, p, axis, angle, body } => {
                out.extend(category.iter().chain([p]).chain(axis.iter()).chain(angle.iter()).copied());
                reads_of_nodes(body, out);
            }
            Node::Illuminate { p, axis, angle, body } => {
                out.extend([p].into_iter().chain(axis.iter()).chain(angle.iter()).copied());
                reads_of_nodes(body, out);
            }
            Node::Solar { axis, angle, body } => {
                out.extend(axis.iter().chain(angle.iter()).copied());
                reads_of_nodes(body, out);
            }
        }
    }
}

/// Whether any instruction or node in `nodes` reads or writes `r`.
fn mentions(nodes: &[Node], r: Reg) -> bool {
    let (mut reads, mut writes) = (HashMap::new(), HashMap::new());
    count_uses(nodes, &mut reads, &mut writes);
    reads.contains_key(&r) || writes.contains_key(&r)
}

/// Copy propagation at the shader's top level, where every point is
/// active: `t = f(...); x = t` becomes `x = f(...)` when the temporary
/// `t` is written and read only there, has `x`'s type and variability,
/// and `f` does not read `x` (nor is `t` a global or a parameter, nor
/// `f` a call when `x` is a global). (`Nf = faceforward(...)`, `Ci =
/// ...`: each saves a copy of the whole grid.) Nested blocks are left alone: there a
/// move writes only the active points.
pub fn propagate_copies(code: &mut Vec<Node>, params: &[ParamInfo], regs: &mut [RegInfo], keep: &HashSet<Reg>) {
    let (mut reads, mut writes) = (HashMap::new(), HashMap::new());
    count_uses(code, &mut reads, &mut writes);
    for p in params {
        count_uses(&p.default, &mut reads, &mut writes);
    }
    let mut args = Vec::new();
    let mut k = 1;
    while k < code.len() {
        let (head, tail) = code.split_at_mut(k);
        let (Node::Inst(prev), Node::Inst(Inst::Move { dst, src })) = (&mut head[k - 1], &tail[0]) else {
            k += 1;
            continue;
        };
        let (dst, t) = (*dst, *src);
        args.clear();
        inst_reads(prev, &mut args);
        let (ti, di) = (&regs[t as usize], &regs[dst as usize]);
        let fits = !ti.var
            && !keep.contains(&t)
            && ti.ty == di.ty
            && ti.varying == di.varying
            && reads.get(&t) == Some(&1)
            && writes.get(&t) == Some(&1)
            && !args.contains(&dst)
            // Some built-ins read globals they are not given (calculatenormal
            // falls back on N, the lighting functions read P): a call never
            // writes a global directly.
            && !(keep.contains(&dst) && matches!(prev, Inst::Call { .. }));
        match inst_dst_mut(prev) {
            Some(d) if fits && *d == t => {
                *d = dst;
                code.remove(k);
                // Written whole before anything reads it: no need to
                // start zeroed.
                if !keep.contains(&dst) && !mentions(&code[..k - 1], dst) {
                    regs[dst as usize].zero = false;
                }
            }
            _ => k += 1,
        }
    }
}
