//! A stage's override constants resolved, and the branches they rule out removed, before
//! the driver sees the shader.
//!
//! wgpu resolves overrides too, but it hands the driver every branch: a direct-light
//! render's trace shader still carries the bounce loop's BSDF sampling, the histogram
//! accumulation and the area lights, guarded by constant-false conditions. The driver
//! removes them in the end, but only after inlining and converting all of it; lavapipe's
//! front end runs on every process start, before Mesa's shader cache is consulted, so
//! the dead text is paid at every render (most of a warm render of the plane, before this
//! pass: docs/performance.md, "Measurements behind the code").
//! Here each `if` whose condition the
//! constants decide (directly, through `&&`, `||` and `!`, or through the locals naga
//! evaluates `a && b` into) is replaced by the branch taken, statements after a certain
//! `return` or `break` are dropped, and so are the functions no longer called (naga's
//! compaction). What runs is unchanged: the same statements in the same order.

use std::collections::{HashMap, HashSet};

use naga::{Block, Expression, Handle, Literal, LocalVariable, Module, Statement};

/// `module` (validated, with `info`) with `constants` applied to its overrides and the
/// compute entry point `main` kept alone, every constant-decided `if` reduced to the
/// branch taken; revalidated with `validator`.
pub fn specialize(
    module: &Module,
    info: &naga::valid::ModuleInfo,
    constants: &[(&str, f64)],
    validator: &mut naga::valid::Validator,
) -> Result<Module, String> {
    let constants: naga::back::PipelineConstants = constants
        .iter()
        .map(|&(name, value)| (name.to_string(), value))
        .collect();
    let (resolved, _) = naga::back::pipeline_constants::process_overrides(
        module,
        info,
        Some((naga::ShaderStage::Compute, "main")),
        &constants,
    )
    .map_err(|e| format!("override constants: {e}"))?;
    let mut module = resolved.into_owned();
    let globals = Globals {
        constants: module.constants.clone(),
        expressions: module.global_expressions.clone(),
    };
    let functions = module.functions.iter_mut().map(|(_, f)| f);
    for function in functions.chain(module.entry_points.iter_mut().map(|e| &mut e.function)) {
        prune_function(function, &globals);
    }
    naga::compact::compact(&mut module, naga::compact::KeepUnused::No);
    validator
        .validate(&module)
        .map_err(|e| format!("specialised module does not validate: {}", e.as_inner()))?;
    Ok(module)
}

/// The module's resolved constants.
struct Globals {
    constants: naga::Arena<naga::Constant>,
    expressions: naga::Arena<Expression>,
}

/// What is known in one function while walking it in execution order: its expressions;
/// the boolean locals that hold a constant at this point; the loads that read one.
struct Facts<'a> {
    globals: &'a Globals,
    expressions: &'a naga::Arena<Expression>,
    /// Locals whose last store, on every way here, wrote this constant.
    known: HashMap<Handle<LocalVariable>, bool>,
    /// Loads evaluated where their local was known.
    loaded: HashMap<Handle<Expression>, bool>,
    /// Expressions of removed code (emitted there, or results of its statements).
    dead: HashSet<Handle<Expression>>,
}

impl Facts<'_> {
    /// The value of a boolean the constants decide, if they do: a constant; a `&&`,
    /// `||` or `!` that a constant side settles (`HAS_GGX && m.kind == KIND_GGX`); a
    /// load of a local that held a constant (naga evaluates `a && b` into a local, a
    /// store in each branch of an `if a`).
    fn decided(&self, condition: Handle<Expression>) -> Option<bool> {
        use naga::{BinaryOperator as B, UnaryOperator as U};
        let literal = |e: &Expression| match *e {
            Expression::Literal(Literal::Bool(b)) => Some(b),
            _ => None,
        };
        match self.expressions[condition] {
            Expression::Constant(c) => {
                literal(&self.globals.expressions[self.globals.constants[c].init])
            }
            Expression::Binary {
                op: op @ (B::LogicalAnd | B::LogicalOr),
                left,
                right,
            } => {
                // The value that settles the operator whatever the other side is.
                let settles = op == B::LogicalOr;
                match (self.decided(left), self.decided(right)) {
                    (Some(a), _) | (_, Some(a)) if a == settles => Some(settles),
                    (Some(a), Some(_)) => Some(a),
                    _ => None,
                }
            }
            Expression::Unary {
                op: U::LogicalNot,
                expr,
            } => self.decided(expr).map(|b| !b),
            Expression::Load { .. } => self.loaded.get(&condition).copied(),
            ref e => literal(e),
        }
    }

    fn local_of(&self, pointer: Handle<Expression>) -> Option<Handle<LocalVariable>> {
        match self.expressions[pointer] {
            Expression::LocalVariable(v) => Some(v),
            _ => None,
        }
    }

    /// Forgets every local `block` may write (stores, pointers handed to calls or
    /// atomics).
    fn forget_written_in(&mut self, block: &Block) {
        let mut written = Vec::new();
        visit(block, &mut |statement| match *statement {
            Statement::Store { pointer, .. } | Statement::Atomic { pointer, .. } => {
                written.push(pointer)
            }
            Statement::Call { ref arguments, .. } => written.extend(arguments),
            _ => {}
        });
        for pointer in written {
            if let Some(v) = self.local_of(pointer) {
                self.known.remove(&v);
            }
        }
    }
}

fn prune_function(function: &mut naga::Function, globals: &Globals) {
    let mut facts = Facts {
        globals,
        expressions: &function.expressions,
        known: HashMap::new(),
        loaded: HashMap::new(),
        dead: HashSet::new(),
    };
    // A local read through an access chain (`v.x`) may be written through one too.
    let escapes: Vec<Handle<LocalVariable>> = function
        .expressions
        .iter()
        .filter_map(|(_, e)| match *e {
            Expression::Access { base, .. } | Expression::AccessIndex { base, .. } => {
                facts.local_of(base)
            }
            _ => None,
        })
        .collect();
    let mut initial = HashMap::new();
    for (v, local) in function.local_variables.iter() {
        let value = match local.init {
            Some(init) => facts.decided(init),
            None => Some(false), // the zero value (for a bool; others never load as one)
        };
        if let Some(value) = value.filter(|_| !escapes.contains(&v)) {
            initial.insert(v, value);
        }
    }
    facts.known = initial;
    let body = std::mem::take(&mut function.body);
    function.body = prune(body, &mut facts, &escapes);
    let dead = facts.dead;
    // A `let` in a removed branch still names its expression, which would keep it alive
    // through compaction with nothing left to evaluate it.
    function.named_expressions.retain(|h, _| !dead.contains(h));
}

/// Calls `f` on every statement of `block`, nested ones included.
fn visit(block: &Block, f: &mut impl FnMut(&Statement)) {
    for statement in block.iter() {
        f(statement);
        match *statement {
            Statement::Block(ref b) => visit(b, f),
            Statement::If {
                ref accept,
                ref reject,
                ..
            } => {
                visit(accept, f);
                visit(reject, f);
            }
            Statement::Loop {
                ref body,
                ref continuing,
                ..
            } => {
                visit(body, f);
                visit(continuing, f);
            }
            Statement::Switch { ref cases, .. } => {
                for case in cases {
                    visit(&case.body, f);
                }
            }
            _ => {}
        }
    }
}

/// Adds to `dead` every expression `block` evaluates (its emitted ranges and the results
/// of its calls, atomics and other statements that produce one).
fn evaluated_in(block: &Block, dead: &mut HashSet<Handle<Expression>>) {
    visit(block, &mut |statement| match *statement {
        Statement::Emit(ref range) => dead.extend(range.clone()),
        Statement::Call {
            result: Some(h), ..
        }
        | Statement::Atomic {
            result: Some(h), ..
        }
        | Statement::WorkGroupUniformLoad { result: h, .. }
        | Statement::SubgroupBallot { result: h, .. }
        | Statement::SubgroupGather { result: h, .. }
        | Statement::SubgroupCollectiveOperation { result: h, .. } => {
            dead.insert(h);
        }
        _ => {}
    });
}

/// Does `block` always leave by `return`, `break`, `continue` or `discard`?
fn leaves(block: &Block) -> bool {
    match block.last() {
        Some(
            Statement::Return { .. } | Statement::Kill | Statement::Break | Statement::Continue,
        ) => true,
        Some(Statement::Block(b)) => leaves(b),
        _ => false,
    }
}

/// `block` walked in execution order with what `facts` knows, constant-decided `if`s
/// replaced by the branch taken and the statements after a certain exit dropped.
fn prune(block: Block, facts: &mut Facts, escapes: &[Handle<LocalVariable>]) -> Block {
    let mut out = Block::with_capacity(block.len());
    let mut statements = block.span_into_iter();
    while let Some((statement, span)) = statements.next() {
        let statement = match statement {
            Statement::Emit(range) => {
                for h in range.clone() {
                    if let Expression::Load { pointer } = facts.expressions[h]
                        && let Some(value) =
                            facts.local_of(pointer).and_then(|v| facts.known.get(&v))
                    {
                        facts.loaded.insert(h, *value);
                    }
                }
                Statement::Emit(range)
            }
            Statement::Store { pointer, value } => {
                if let Some(v) = facts.local_of(pointer) {
                    match facts.decided(value).filter(|_| !escapes.contains(&v)) {
                        Some(b) => facts.known.insert(v, b),
                        None => facts.known.remove(&v),
                    };
                }
                Statement::Store { pointer, value }
            }
            Statement::If {
                condition,
                accept,
                reject,
            } => prune_if(condition, accept, reject, facts, escapes),
            Statement::Block(b) => Statement::Block(prune(b, facts, escapes)),
            Statement::Loop {
                body,
                continuing,
                break_if,
            } => prune_loop(body, continuing, break_if, facts, escapes),
            Statement::Switch { selector, cases } => prune_switch(selector, cases, facts, escapes),
            Statement::Call {
                function,
                arguments,
                result,
            } => {
                let written: Vec<_> = arguments
                    .iter()
                    .filter_map(|&a| facts.local_of(a))
                    .collect();
                for v in written {
                    facts.known.remove(&v);
                }
                Statement::Call {
                    function,
                    arguments,
                    result,
                }
            }
            Statement::Atomic {
                pointer,
                fun,
                value,
                result,
            } => {
                if let Some(v) = facts.local_of(pointer) {
                    facts.known.remove(&v);
                }
                Statement::Atomic {
                    pointer,
                    fun,
                    value,
                    result,
                }
            }
            other => other,
        };
        let exits = match &statement {
            Statement::Return { .. } | Statement::Kill | Statement::Break | Statement::Continue => {
                true
            }
            Statement::Block(b) => leaves(b),
            _ => false,
        };
        out.push(statement, span);
        if exits {
            // Never reached.
            let rest = Block::from_vec(statements.map(|(s, _)| s).collect());
            evaluated_in(&rest, &mut facts.dead);
            break;
        }
    }
    out
}

/// An `if`: the branch taken when `facts` decide its condition (the other one's
/// expressions become dead), else both branches pruned, and known after it what both
/// ways that reach its end agree on.
fn prune_if(
    condition: Handle<Expression>,
    accept: Block,
    reject: Block,
    facts: &mut Facts,
    escapes: &[Handle<LocalVariable>],
) -> Statement {
    if let Some(taken) = facts.decided(condition) {
        let (branch, dropped) = if taken {
            (accept, reject)
        } else {
            (reject, accept)
        };
        evaluated_in(&dropped, &mut facts.dead);
        return Statement::Block(prune(branch, facts, escapes));
    }
    let before = facts.known.clone();
    let accept = prune(accept, facts, escapes);
    let after_accept = std::mem::replace(&mut facts.known, before);
    let reject = prune(reject, facts, escapes);
    // Known after the `if`: what both ways agree on (a way that leaves does not reach it).
    facts.known = match (leaves(&accept), leaves(&reject)) {
        (true, false) => facts.known.clone(),
        (false, true) => after_accept,
        _ => facts
            .known
            .iter()
            .filter(|(v, b)| after_accept.get(v) == Some(b))
            .map(|(v, b)| (*v, *b))
            .collect(),
    };
    Statement::If {
        condition,
        accept,
        reject,
    }
}

/// A loop: inside and after it, only what it never writes stays known.
fn prune_loop(
    body: Block,
    continuing: Block,
    break_if: Option<Handle<Expression>>,
    facts: &mut Facts,
    escapes: &[Handle<LocalVariable>],
) -> Statement {
    facts.forget_written_in(&body);
    facts.forget_written_in(&continuing);
    let kept = facts.known.clone();
    let body = prune(body, facts, escapes);
    facts.known = kept.clone();
    let continuing = prune(continuing, facts, escapes);
    facts.known = kept;
    Statement::Loop {
        body,
        continuing,
        break_if,
    }
}

/// A switch: each case pruned from what holds before it, and after it only what no case
/// writes stays known.
fn prune_switch(
    selector: Handle<Expression>,
    cases: Vec<naga::SwitchCase>,
    facts: &mut Facts,
    escapes: &[Handle<LocalVariable>],
) -> Statement {
    for case in &cases {
        facts.forget_written_in(&case.body);
    }
    let kept = facts.known.clone();
    let cases = cases
        .into_iter()
        .map(|case| {
            facts.known = kept.clone();
            naga::SwitchCase {
                body: prune(case.body, facts, escapes),
                ..case
            }
        })
        .collect();
    facts.known = kept;
    Statement::Switch { selector, cases }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shaders::{self, Build, Lanes};

    const TOY: &str = "
override USE_HELPER: bool = false;
override K: u32 = 1u;
@group(0) @binding(0) var<storage, read_write> out: array<u32>;
fn helper(x: u32) -> u32 { return x * 3u; }
@compute @workgroup_size(1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    var v = id.x;
    if USE_HELPER { let h = helper(v); v = h + 1u; }
    if K == 2u && id.x > 3u { v = 0u; }
    if id.x > 5u { v += 1u; }
    out[id.x] = v;
}";

    fn toy(constants: &[(&str, f64)]) -> Module {
        let module = naga::front::wgsl::parse_str(TOY).unwrap();
        let mut validator = shaders::validator_for(Lanes::Single);
        let info = validator.validate(&module).unwrap();
        specialize(&module, &info, constants, &mut validator).unwrap()
    }

    fn function_names(module: &Module) -> Vec<&str> {
        let names = module
            .functions
            .iter()
            .filter_map(|(_, f)| f.name.as_deref());
        names.collect()
    }

    /// Counts the `if`s left in a block, nested ones included.
    fn ifs(block: &Block) -> usize {
        block
            .iter()
            .map(|s| match s {
                Statement::If { accept, reject, .. } => 1 + ifs(accept) + ifs(reject),
                Statement::Block(b) => ifs(b),
                Statement::Loop {
                    body, continuing, ..
                } => ifs(body) + ifs(continuing),
                _ => 0,
            })
            .sum()
    }

    #[test]
    fn branches_the_constants_rule_out_are_gone_the_others_stay() {
        let off = toy(&[]);
        assert!(off.overrides.is_empty());
        assert_eq!(
            function_names(&off),
            Vec::<&str>::new(),
            "helper is never called"
        );
        // Left: `id.x > 5u`. `K == 2u && ...` is false whatever id is.
        assert_eq!(ifs(&off.entry_points[0].function.body), 1);
        let on = toy(&[("USE_HELPER", 1.0), ("K", 2.0)]);
        assert_eq!(function_names(&on), ["helper"]);
        // Left: `K == 2u && id.x > 3u`, now decided by `id`, and `id.x > 5u`.
        assert_eq!(ifs(&on.entry_points[0].function.body), 2);
    }

    fn spirv_words(module: &Module) -> usize {
        let info = shaders::validator_for(Lanes::Single)
            .validate(module)
            .unwrap();
        naga::back::spv::write_vec(module, &info, &Default::default(), None)
            .unwrap()
            .len()
    }

    /// The trace stage of a direct-light render (one bounce, no emitters, no spot) loses
    /// the area lights and the BSDF sampling of the bounce loop; with emitters it keeps
    /// the area lights.
    #[test]
    fn a_direct_light_trace_stage_loses_what_it_never_runs() {
        let (module, info) = shaders::TRACE
            .validated_with(Lanes::Single, None, Build::Records)
            .unwrap();
        let mut validator = shaders::validator_for(Lanes::Single);
        let direct = [
            ("MAX_BOUNCES", 1.0),
            ("HAS_EMITTERS", 0.0),
            ("HAS_GGX", 0.0),
        ];
        let lean = specialize(&module, &info, &direct, &mut validator).unwrap();
        let names = function_names(&lean);
        for gone in [
            "area_light",
            "pick_emitter",
            "ggx_sample_vndf",
            "bsdf_sample",
        ] {
            assert!(!names.contains(&gone), "{gone} left in {names:?}");
        }
        let lit = [
            ("MAX_BOUNCES", 4.0),
            ("HAS_EMITTERS", 1.0),
            ("HAS_GGX", 1.0),
        ];
        let full = specialize(&module, &info, &lit, &mut validator).unwrap();
        assert!(function_names(&full).contains(&"area_light"));
        // The whole module with the same constants resolved, as wgpu would hand it on.
        let constants = direct.iter().map(|&(n, v)| (n.to_string(), v)).collect();
        let (resolved, _) = naga::back::pipeline_constants::process_overrides(
            &module,
            &info,
            Some((naga::ShaderStage::Compute, "main")),
            &constants,
        )
        .unwrap();
        let (lean_words, whole_words) = (spirv_words(&lean), spirv_words(&resolved));
        assert!(
            10 * lean_words < 7 * whole_words,
            "{lean_words} SPIR-V words specialised against {whole_words}"
        );
    }
}
