//! Compiler phase 4: optimise with Symbolica's evaluator (Horner schemes and common
//! subexpression elimination), export its instruction stream, and emit Rust with
//! `quote`, parse it back with `syn` and format it with `prettyplease`. The form each
//! entry of B is emitted from is [`crate::forms`]' choice; the generated file is laid
//! out in sections, each opened by a comment.

use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::{format_ident, quote};
use symbolica::atom::{Atom, AtomCore};
use symbolica::evaluate::{ExportedInstructions, Instruction, Slot};

use crate::derive::{derive, zero, Derivation, Input, Layout, Mode};
use crate::error::CodegenError;
use crate::forms::{cheapest_form, gravity_form, whole_block_form, MassForm, MassForms};
use crate::model::Model;

/// Operation counts of one generated function.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct OpCount {
    /// Additions and subtractions.
    pub additions: usize,
    /// Multiplications.
    pub multiplications: usize,
    /// Divisions (inversions).
    pub inversions: usize,
    /// Square roots and other function calls.
    pub function_calls: usize,
}

impl OpCount {
    fn total(&self) -> usize {
        self.additions + self.multiplications + self.inversions + self.function_calls
    }
    fn tokens(&self) -> TokenStream {
        let (a, m, i, f) = (self.additions, self.multiplications, self.inversions, self.function_calls);
        quote! {
            crate::specs::prelude::OperationCount { additions: #a, multiplications: #m, inversions: #i, function_calls: #f }
        }
    }
}

/// A generated variant's summary, for the file header and the build log.
#[derive(Debug, Clone)]
pub struct VariantSummary {
    /// Module name.
    pub module: String,
    /// Operations of the fused evaluation (both stages plus square roots).
    pub ops: OpCount,
    /// Operations of `mass_matrix_and_derivatives` (folded variants only).
    pub mass_matrix_ops: Option<OpCount>,
    /// Form of B and ∂B/∂q the fused evaluation was optimised from.
    pub mass_form: MassForms,
    /// Form of τ_g and V in the fused evaluation (normal or link form).
    pub gravity_form: MassForm,
    /// Outputs that are exactly zero.
    pub zero_outputs: usize,
    /// Total outputs.
    pub outputs: usize,
    /// Wall time of the symbolic derivation \[s\].
    pub derive_seconds: f64,
    /// Wall time of the evaluator optimisation and emission \[s\].
    pub optimize_seconds: f64,
    /// Cumulative time after each derivation step \[s\].
    pub profile: Vec<(String, f64)>,
}

impl VariantSummary {
    /// The summary of variant `module` derived as `der`, with its fused evaluation's
    /// operations and forms and the (derivation, optimisation) wall times; no
    /// mass-matrix function.
    fn of(
        module: &str,
        der: &Derivation,
        ops: OpCount,
        mass_form: MassForms,
        gravity_form: MassForm,
        (derive_seconds, optimize_seconds): (f64, f64),
    ) -> Self {
        VariantSummary {
            module: module.into(),
            ops,
            mass_matrix_ops: None,
            mass_form,
            gravity_form,
            zero_outputs: der.zero_outputs,
            outputs: der.fused_outputs,
            derive_seconds,
            optimize_seconds,
            profile: der.profile.clone(),
        }
    }
}

struct Stage {
    statements: Vec<TokenStream>,
    outputs: Vec<TokenStream>,
    ops: OpCount,
}

/// Horner schemes the optimizer tries for an emitted evaluator.
const HORNER_ITERATIONS: usize = 50;
/// Horner schemes tried when only comparing the forms of B (the ranking rarely changes,
/// and the comparisons are most of the optimizer's time).
const RANKING_HORNER_ITERATIONS: usize = 10;

fn lit(v: f64) -> TokenStream {
    let l = Literal::f64_suffixed(v);
    if v < 0.0 {
        let l = Literal::f64_suffixed(-v);
        quote!((-#l))
    } else {
        quote!(#l)
    }
}

/// Optimises `exprs` over `params` and turns the instruction stream into statements.
/// `inputs` gives the Rust expression of each parameter; `tag` prefixes the temporaries.
fn stage(
    file: &str,
    exprs: &[Atom],
    params: &[Atom],
    inputs: &[TokenStream],
    tag: &str,
    horner_iterations: usize,
) -> Result<Stage, CodegenError> {
    let fail = |m: String| CodegenError::Derivation { file: file.to_string(), message: m };
    if exprs.is_empty() {
        return Ok(Stage { statements: vec![], outputs: vec![], ops: OpCount::default() });
    }
    let evaluator = Atom::evaluator_multiple(exprs, params)
        .cores(1)
        .horner_iterations(horner_iterations)
        .build()
        .map_err(|e| fail(format!("{e:?}")))?;
    let c = evaluator.count_operations();
    let ops = OpCount {
        additions: c.additions,
        multiplications: c.multiplications,
        inversions: c.inversions,
        function_calls: c.function_calls,
    };
    let evaluator = evaluator.map_coeff(&|x| x.re.to_f64());
    let ExportedInstructions { output_count, instructions, constants, sub_evaluators, temporary_count, .. } =
        evaluator.export_instructions();
    if !sub_evaluators.is_empty() {
        return Err(fail("unexpected sub-evaluators in the instruction stream".into()));
    }
    let temp = |i: usize| format_ident!("{}t{}", tag, i);
    let out = |i: usize| format_ident!("{}o{}", tag, i);
    let slot = |s: &Slot| -> TokenStream {
        match s {
            Slot::Param(i) => inputs[*i].clone(),
            Slot::Const(i) => lit(constants[*i]),
            Slot::Temp(i) => {
                let t = temp(*i);
                quote!(#t)
            }
            Slot::Out(i) => {
                let o = out(*i);
                quote!(#o)
            }
        }
    };
    let target = |s: &Slot| -> Result<Ident, CodegenError> {
        match s {
            Slot::Temp(i) => Ok(temp(*i)),
            Slot::Out(i) => Ok(out(*i)),
            other => Err(fail(format!("instruction writes to {other:?}"))),
        }
    };
    let mut assigned = vec![false; output_count];
    let mut statements = Vec::new();
    for ins in &instructions {
        let (dst, value) = match ins {
            Instruction::Add(o, args, _) => (o, join(args.iter().map(slot), quote!(+))),
            Instruction::Mul(o, args, _) => (o, join(args.iter().map(slot), quote!(*))),
            Instruction::Pow(o, b, e, _) => {
                let b = slot(b);
                let v = match *e {
                    -1 => quote!(1.0 / #b),
                    2 => quote!(#b * #b),
                    -2 => quote!(1.0 / (#b * #b)),
                    e => {
                        let e = e as i32;
                        quote!(#b.powi(#e))
                    }
                };
                (o, v)
            }
            Instruction::Assign(o, v) => (o, slot(v)),
            other => return Err(fail(format!("unsupported instruction {other}"))),
        };
        if let Slot::Out(i) = dst {
            assigned[*i] = true;
        }
        let dst = target(dst)?;
        statements.push(quote!(#dst = #value;));
    }
    // One `let` binds every temporary and output: a `let` per value would nest a
    // debug-info scope per value, thousands deep, which LLVM's DWARF writer cannot take.
    let names: Vec<Ident> = (0..temporary_count).map(temp).chain((0..output_count).map(out)).collect();
    if !names.is_empty() {
        let count = names.len();
        statements.insert(0, quote!(let [#(mut #names),*]: [f64; #count] = [0.0; #count];));
    }
    let outputs = (0..output_count)
        .map(|i| {
            if assigned[i] {
                let o = out(i);
                quote!(#o)
            } else {
                quote!(0.0_f64)
            }
        })
        .collect();
    Ok(Stage { statements, outputs, ops })
}

/// `a op b op c ...`.
fn join(mut terms: impl Iterator<Item = TokenStream>, op: TokenStream) -> TokenStream {
    let mut out = terms.next().unwrap_or_else(|| quote!(0.0_f64));
    for t in terms {
        out = quote!(#out #op #t);
    }
    out
}

fn input_tokens(model: &Model, der: &Derivation, inputs: &[Input]) -> Vec<TokenStream> {
    inputs
        .iter()
        .map(|i| match i {
            Input::Sin(k) => {
                let id = format_ident!("sin_{}", model.coordinates[*k].name);
                quote!(#id)
            }
            Input::Cos(k) => {
                let id = format_ident!("cos_{}", model.coordinates[*k].name);
                quote!(#id)
            }
            Input::Parameter(k) => {
                let id = format_ident!("par_{}", model.parameters[*k].name);
                quote!(#id)
            }
            Input::Derived(k) => {
                let id = format_ident!("derived_{}", k);
                quote!(#id)
            }
            Input::InverseLength(k) => {
                let id = format_ident!("inv_len_{}", model.links[*k].name);
                quote!(#id)
            }
            Input::LinkQuantity(k) => {
                let id = format_ident!("{}", der.link_quantities[*k].name);
                quote!(#id)
            }
        })
        .collect()
}

/// B and ∂B/∂q in `form`, in output order (`normal`: the normal form's).
fn form_block(form: MassForm, der: &Derivation, normal: &[Atom]) -> Vec<Atom> {
    match form {
        MassForm::Normal => normal.to_vec(),
        MassForm::Structured => der.structured_mass.clone(),
        MassForm::Link => der.link_mass.clone(),
        MassForm::LinkStructured => der.link_structured_mass.clone(),
    }
}

/// Which outputs a generated function computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Outputs {
    /// Everything: the fused evaluation into `Output`.
    All,
    /// B and ∂B/∂q only, into two nalgebra matrices.
    MassMatrix,
    /// What statics need: gravity, link lengths and gradients, point positions, the
    /// first mass moment Σ m r and the total mass.
    Statics,
    /// The momentum matrix A and ∂A/∂q, the mass moment and the total mass.
    Momentum,
}

/// A section comment in the generated code: a marker statement or item that
/// [`section_comments`] turns into a `//` line after formatting.
fn section(title: &str) -> TokenStream {
    quote!(__section!(#title);)
}

/// Turns the [`section`] markers of formatted code (on one line, or broken over
/// several by the formatter) into comment lines.
fn section_comments(code: &str) -> String {
    let mut out = String::with_capacity(code.len());
    let mut marker: Option<(String, String)> = None; // (indent, text so far)
    for line in code.lines() {
        let trimmed = line.trim_start();
        if let Some((_, text)) = marker.as_mut() {
            text.push_str(trimmed);
        } else if trimmed.starts_with("__section!(") {
            marker = Some((line[..line.len() - trimmed.len()].to_string(), trimmed.to_string()));
        } else {
            out.push_str(line);
            out.push('\n');
            continue;
        }
        if let Some((indent, text)) = marker.take_if(|(_, t)| t.ends_with(");")) {
            let title = text.split_once('"').and_then(|(_, r)| r.rsplit_once('"')).map_or("", |(t, _)| t);
            out.push_str(&format!("{indent}// {title}\n"));
        }
    }
    out
}

/// The optimised stages one variant's functions share: the squared link lengths
/// (stage 1) and the link quantities, with the inputs the mass block is optimised over.
struct Stages {
    lengths: Stage,
    link_quantities: Stage,
    /// Stage 2's atoms and the link quantities' symbols.
    atoms: Vec<Atom>,
    /// Their Rust expressions.
    inputs: Vec<TokenStream>,
}

impl Stages {
    fn new(model: &Model, der: &Derivation) -> Result<Stages, CodegenError> {
        let lengths = stage(
            &model.file,
            &der.length_squared,
            &der.stage1_atoms,
            &input_tokens(model, der, &der.stage1_inputs),
            "a",
            HORNER_ITERATIONS,
        )?;
        let inputs2 = input_tokens(model, der, &der.stage2_inputs);
        let link_values: Vec<Atom> = der.link_quantities.iter().map(|q| q.value.clone()).collect();
        let link_quantities = stage(&model.file, &link_values, &der.stage2_atoms, &inputs2, "b", HORNER_ITERATIONS)?;
        let mut atoms = der.stage2_atoms.clone();
        atoms.extend(der.link_quantities.iter().map(|q| q.symbol.clone()));
        let mut inputs = inputs2;
        inputs.extend((0..der.link_quantities.len()).map(|k| {
            let id = format_ident!("{}", der.link_quantities[k].name);
            quote!(#id)
        }));
        Ok(Stages { lengths, link_quantities, atoms, inputs })
    }

    /// Operations of `exprs` over these inputs, with the ranking's Horner schemes.
    fn operations(&self, file: &str, exprs: &[Atom]) -> Result<usize, CodegenError> {
        Ok(stage(file, exprs, &self.atoms, &self.inputs, "", RANKING_HORNER_ITERATIONS)?.ops.total())
    }
}

/// The outputs `wanted` with each entry of B (and its derivatives) in its cheapest form
/// ([`crate::forms`]): the expanded normal form is short where few terms survive the
/// expansion; the structured form where squares of long sums, such as a slew inertia
/// Σ m y², would expand into many; the link forms where a link's unit vector and rates,
/// as variables, keep |u| = 1 exact and the powers of 1/ℓ out.
fn choose_mass_forms(
    model: &Model,
    der: &Derivation,
    wanted: &[Atom],
    stages: &Stages,
    layout: Layout,
) -> Result<(Vec<Atom>, MassForms), CodegenError> {
    let n = layout.n;
    let blocks: Vec<Vec<Atom>> =
        MassForm::ALL.iter().map(|f| form_block(*f, der, &wanted[..layout.gravity()])).collect();
    let mut chosen = wanted.to_vec();
    let mut forms = Vec::with_capacity(layout.tri());
    for i in 0..n {
        for j in i..n {
            let group: Vec<usize> = std::iter::once(layout.mass() + layout.tri_index(i, j))
                .chain((0..n).map(|k| layout.dmass(k) + layout.tri_index(i, j)))
                .filter(|&o| !wanted[o].is_zero())
                .collect();
            if group.is_empty() {
                continue;
            }
            let mut costs = [0; 4];
            for (f, block) in blocks.iter().enumerate() {
                let exprs: Vec<Atom> = group.iter().map(|&o| block[o].clone()).collect();
                costs[f] = stages.operations(&model.file, &exprs)?;
            }
            let form = cheapest_form(&costs);
            let f = MassForm::ALL.iter().position(|x| *x == form).expect("one of ALL");
            for &o in &group {
                chosen[o] = blocks[f][o].clone();
            }
            forms.push(((i, j), form));
        }
    }
    let per_entry = stages.operations(&model.file, &chosen)?;
    let mut whole = [0; 4];
    let mut whole_outputs = Vec::with_capacity(4);
    for (f, block) in blocks.iter().enumerate() {
        let mut all = wanted.to_vec();
        all[..layout.gravity()].clone_from_slice(block);
        whole[f] = stages.operations(&model.file, &all)?;
        whole_outputs.push(all);
    }
    match whole_block_form(per_entry, &whole) {
        Some(form) => {
            let f = MassForm::ALL.iter().position(|x| *x == form).expect("one of ALL");
            let forms = MassForms(forms.iter().map(|(at, _)| (*at, form)).collect());
            Ok((whole_outputs.swap_remove(f), forms))
        }
        None => Ok((chosen, MassForms(forms))),
    }
}

/// τ_g and V in the link form in `chosen`, where that is cheaper; returns the form.
fn choose_gravity_form(
    model: &Model,
    der: &Derivation,
    wanted: &[Atom],
    chosen: &mut [Atom],
    stages: &Stages,
    layout: Layout,
) -> Result<MassForm, CodegenError> {
    let at: Vec<usize> = (0..layout.n).map(|k| layout.gravity() + k).chain([layout.potential()]).collect();
    let normal: Vec<Atom> = at.iter().map(|&o| wanted[o].clone()).collect();
    let link = stages.operations(&model.file, &der.link_gravity)?;
    let form = gravity_form(stages.operations(&model.file, &normal)?, link);
    if form == MassForm::Link {
        for (t, &o) in at.iter().enumerate() {
            chosen[o] = der.link_gravity[t].clone();
        }
    }
    Ok(form)
}

/// The body of one variant's fused evaluation (or of its mass-matrix part), its
/// operations and the forms it was built from.
fn variant_body(
    model: &Model,
    der: &Derivation,
    part: Outputs,
) -> Result<(TokenStream, OpCount, MassForms, MassForm), CodegenError> {
    let layout = Layout { n: model.coordinates.len(), links: model.links.len(), points: model.points.len() };
    // The fused evaluation leaves out the mass moment (the simulator's hot path does not
    // need it); the statics function computes only gravity, the link gradients, the point
    // positions and the mass moment.
    let moment = layout.mass_moment()..layout.total_mass() + 1;
    let statics = |i: usize| {
        (layout.gravity()..layout.length_gradients() + layout.links * layout.n).contains(&i)
            || moment.contains(&i)
            || (0..layout.points).any(|p| (layout.point(p)..layout.point(p) + 3).contains(&i))
    };
    let momentum = |i: usize| i >= layout.momentum() || moment.contains(&i);
    let keep = |keep: bool, o: &Atom| if keep { o.clone() } else { zero() };
    let mut wanted: Vec<Atom> = match part {
        Outputs::All => der.outputs.iter().enumerate().map(|(i, o)| keep(!momentum(i), o)).collect(),
        Outputs::MassMatrix => der.outputs[..layout.gravity()].to_vec(),
        Outputs::Statics => der.outputs.iter().enumerate().map(|(i, o)| keep(statics(i), o)).collect(),
        Outputs::Momentum => der.outputs.iter().enumerate().map(|(i, o)| keep(momentum(i), o)).collect(),
    };
    if part != Outputs::Momentum {
        // The momentum block is the momentum function's alone.
        wanted.truncate(layout.momentum());
    }
    let wanted = &wanted[..];
    let stages = Stages::new(model, der)?;
    let (mut chosen, form) = match part {
        Outputs::Statics | Outputs::Momentum => (wanted.to_vec(), MassForms(Vec::new())),
        _ => choose_mass_forms(model, der, wanted, &stages, layout)?,
    };
    let gravity = match part {
        Outputs::All => choose_gravity_form(model, der, wanted, &mut chosen, &stages, layout)?,
        Outputs::MassMatrix | Outputs::Statics | Outputs::Momentum => MassForm::Normal,
    };
    let uses_links = form.0.iter().any(|(_, f)| f.is_link()) || gravity.is_link();
    if uses_links && part == Outputs::All {
        // The link length gradients and Hessians are link quantities already.
        for q in &der.link_quantities {
            if let Some(o) = q.output {
                chosen[o] = q.symbol.clone();
            }
        }
    }
    let s2 = stage(&model.file, &chosen, &stages.atoms, &stages.inputs, "", HORNER_ITERATIONS)?;
    let Stages { lengths: s1, link_quantities, .. } = stages;
    let sb = if uses_links {
        link_quantities
    } else {
        Stage { statements: vec![], outputs: vec![], ops: OpCount::default() }
    };
    let ops = OpCount {
        additions: s1.ops.additions + sb.ops.additions + s2.ops.additions,
        multiplications: s1.ops.multiplications + sb.ops.multiplications + s2.ops.multiplications,
        inversions: s1.ops.inversions + sb.ops.inversions + s2.ops.inversions,
        function_calls: s1.ops.function_calls + sb.ops.function_calls + s2.ops.function_calls + model.links.len(),
    };
    let body = body_tokens(model, der, part, [&s1, &sb, &s2], layout);
    Ok((body, ops, form, gravity))
}

/// The statements of a variant's function from its three stages.
fn body_tokens(
    model: &Model,
    der: &Derivation,
    part: Outputs,
    [s1, sb, s2]: [&Stage; 3],
    layout: Layout,
) -> TokenStream {
    let trig = model.coordinates.iter().enumerate().map(|(k, c)| {
        let (s, co) = (format_ident!("sin_{}", c.name), format_ident!("cos_{}", c.name));
        quote!(let (#s, #co) = crate::specs::prelude::sin_cos(q[#k]);)
    });
    let lengths = model.links.iter().enumerate().map(|(j, l)| {
        let id = format_ident!("len_{}", l.name);
        let inv = format_ident!("inv_len_{}", l.name);
        let sq = &s1.outputs[j];
        let name = &l.name;
        let store = matches!(part, Outputs::All | Outputs::Statics).then(|| quote!(out.link_lengths[#j] = #id;));
        quote! {
            let #id = (#sq).sqrt();
            if !(#id > crate::specs::prelude::MIN_LINK_LENGTH) {
                return Err(crate::specs::prelude::KinematicsError::DegenerateLink { link: #name, length: #id });
            }
            // √x · (1/x) rather than 1/√x: the division does not wait for the root.
            let #inv = #id * (1.0 / (#sq));
            #store
        }
    });
    let s1_statements = &s1.statements;
    let sb_statements = &sb.statements;
    let link_bindings = der.link_quantities.iter().zip(&sb.outputs).map(|(q, v)| {
        let id = format_ident!("{}", q.name);
        quote!(let #id: f64 = #v;)
    });
    let s2_statements = &s2.statements;
    let stores = store_tokens(part, &s2.outputs, layout);
    let (trig_section, lengths_section, links_section, outputs_section, stores_section) = (
        section("Sines and cosines of the coordinates, one argument reduction each."),
        section("Stage 1: squared link lengths; the lengths and their inverses."),
        section("The link quantities: unit vectors, length and angle rates and their derivatives."),
        section("Stage 2: the outputs, optimised together (Horner schemes, common subexpressions)."),
        section("Stores into the output."),
    );
    let sb_section = (!sb.statements.is_empty() || !der.link_quantities.is_empty() && !sb.outputs.is_empty())
        .then_some(links_section);
    quote! {
        if !q.iter().all(|v| v.is_finite()) {
            return Err(crate::specs::prelude::KinematicsError::NonFiniteCoordinate);
        }
        #trig_section
        #(#trig)*
        #lengths_section
        #(#s1_statements)*
        #(#lengths)*
        #sb_section
        #(#sb_statements)*
        #(#link_bindings)*
        #outputs_section
        #(#s2_statements)*
        #stores_section
        #(#stores)*
        Ok(())
    }
}

/// The stores of stage 2's outputs into the output fields (both triangles of the
/// symmetric blocks).
fn store_tokens(part: Outputs, v: &[TokenStream], layout: Layout) -> Vec<TokenStream> {
    let n = layout.n;
    let (b, db) = match part {
        Outputs::All => (quote!(out.mass_matrix), quote!(out.dmass_dq)),
        Outputs::MassMatrix | Outputs::Statics | Outputs::Momentum => (quote!(mass_matrix), quote!(dmass_dq)),
    };
    let mut stores = Vec::new();
    if part == Outputs::Momentum {
        for r in 0..6 {
            for k in 0..n {
                let a = &v[layout.momentum() + r * n + k];
                stores.push(quote!(out.matrix[(#r, #k)] = #a;));
                for k2 in 0..n {
                    let da = &v[layout.dmomentum(k2) + r * n + k];
                    stores.push(quote!(out.derivatives[#k2][(#r, #k)] = #da;));
                }
            }
        }
        for r in 0..3 {
            let x = &v[layout.mass_moment() + r];
            stores.push(quote!(out.mass_moment[#r] = #x;));
        }
        let m = &v[layout.total_mass()];
        stores.push(quote!(out.total_mass = #m;));
        return stores;
    }
    if part == Outputs::Statics {
        for i in 0..n {
            let g = &v[layout.gravity() + i];
            stores.push(quote!(out.gravity[#i] = #g;));
            for j in 0..layout.links {
                let g = &v[layout.length_gradients() + j * n + i];
                stores.push(quote!(out.link_length_gradients[(#j, #i)] = #g;));
            }
        }
        for p in 0..layout.points {
            for r in 0..3 {
                let x = &v[layout.point(p) + r];
                stores.push(quote!(out.point_positions[#p][#r] = #x;));
            }
        }
        for r in 0..3 {
            let x = &v[layout.mass_moment() + r];
            stores.push(quote!(out.mass_moment[#r] = #x;));
        }
        let m = &v[layout.total_mass()];
        stores.push(quote!(out.total_mass = #m;));
        return stores;
    }
    let symmetric = |stores: &mut Vec<TokenStream>, target: TokenStream, i: usize, j: usize, value: &TokenStream| {
        stores.push(quote!(#target[(#i, #j)] = #value;));
        if i != j {
            stores.push(quote!(#target[(#j, #i)] = #value;));
        }
    };
    for i in 0..n {
        for j in i..n {
            symmetric(&mut stores, b.clone(), i, j, &v[layout.mass() + layout.tri_index(i, j)]);
            for k in 0..n {
                symmetric(&mut stores, quote!(#db[#k]), i, j, &v[layout.dmass(k) + layout.tri_index(i, j)]);
            }
        }
        if part == Outputs::All {
            let g = &v[layout.gravity() + i];
            stores.push(quote!(out.gravity[#i] = #g;));
        }
    }
    if part == Outputs::MassMatrix {
        return stores;
    }
    for j in 0..layout.links {
        for k in 0..n {
            let g = &v[layout.length_gradients() + j * n + k];
            stores.push(quote!(out.link_length_gradients[(#j, #k)] = #g;));
        }
    }
    for p in 0..layout.points {
        let base = layout.point(p);
        for r in 0..3 {
            let x = &v[base + r];
            stores.push(quote!(out.point_positions[#p][#r] = #x;));
            for k in 0..n {
                let jac = &v[base + 3 + r * n + k];
                stores.push(quote!(out.point_jacobians[#p][(#r, #k)] = #jac;));
            }
        }
    }
    let e = &v[layout.potential()];
    stores.push(quote!(out.potential_energy = #e;));
    for j in 0..layout.links {
        for i in 0..n {
            for k in i..n {
                symmetric(
                    &mut stores,
                    quote!(out.link_length_hessians[#j]),
                    i,
                    k,
                    &v[layout.length_hessian(j) + layout.tri_index(i, k)],
                );
            }
        }
    }
    stores
}

fn str_list<'a>(items: impl Iterator<Item = &'a str>) -> TokenStream {
    let items: Vec<&str> = items.collect();
    quote!(&[#(#items),*])
}

fn camel(name: &str) -> Ident {
    let mut s = String::new();
    for part in name.split('_') {
        let mut cs = part.chars();
        if let Some(c) = cs.next() {
            s.extend(c.to_uppercase());
            s.extend(cs);
        }
    }
    Ident::new(&s, Span::call_site())
}

/// Index constants for the spec's parameters, coordinates, links and points, and an
/// enum of its configurations: code that uses a name breaks at build time when the spec
/// renames it.
fn name_items(model: &Model) -> TokenStream {
    let consts = |names: Vec<&str>| -> Vec<TokenStream> {
        names
            .iter()
            .enumerate()
            .map(|(i, n)| {
                let id = format_ident!("{}", n);
                let doc = format!(" `{n}`.");
                quote!(#[doc = #doc] pub const #id: usize = #i;)
            })
            .collect()
    };
    let mut params = consts(model.parameters.iter().map(|p| p.name.as_str()).collect());
    for (c, p) in params.iter_mut().zip(&model.parameters) {
        let (id, i, doc) = (
            format_ident!("{}", p.name),
            model.parameter_index(&p.name).expect("declared"),
            format!(" `{}` \\[{}\\]: {}.", p.name, p.unit, p.description),
        );
        *c = quote!(#[doc = #doc] pub const #id: usize = #i;);
    }
    let coords = consts(model.coordinates.iter().map(|c| c.name.as_str()).collect());
    let links = consts(model.links.iter().map(|l| l.name.as_str()).collect());
    let points = consts(model.points.iter().map(|p| p.name.as_str()).collect());
    let variants: Vec<Ident> = model.configurations.iter().map(|c| camel(&c.name)).collect();
    let config_names: Vec<&str> = model.configurations.iter().map(|c| c.name.as_str()).collect();
    let config_docs: Vec<String> =
        model.configurations.iter().map(|c| format!("`{}`: {}", c.name, c.description)).collect();
    let indices = 0..model.configurations.len();
    let heading = section("Names of the spec's parameters, coordinates, links, points and configurations.");
    quote! {
        #heading
        /// Index of each parameter in [`PARAMETERS`] (and in the parametric variant's inputs).
        pub mod param { #(#params)* }
        /// Index of each generalized coordinate.
        pub mod coordinate { #(#coords)* }
        /// Index of each link.
        pub mod link { #(#links)* }
        /// Index of each named point.
        pub mod point { #(#points)* }
        /// The spec's configurations.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum Configuration { #(#[doc = #config_docs] #variants,)* }
        impl Configuration {
            /// Every configuration, in spec order.
            pub const ALL: &'static [Configuration] = &[#(Configuration::#variants),*];
            /// Its name in the spec.
            pub fn name(self) -> &'static str {
                match self { #(Configuration::#variants => #config_names,)* }
            }
            /// The configuration named `name`, if the spec has one.
            pub fn from_name(name: &str) -> Option<Configuration> {
                Self::ALL.iter().copied().find(|c| c.name() == name)
            }
            /// What the spec declares of it: values, ranges and strokes.
            pub fn info(self) -> &'static crate::specs::prelude::ConfigurationInfo {
                match self { #(Configuration::#variants => &SPEC.configurations[#indices],)* }
            }
        }
    }
}

/// The folded module of configuration `cfg`, and its summary.
fn folded_module(
    model: &Model,
    cfg: &crate::model::Configuration,
) -> Result<(TokenStream, VariantSummary), CodegenError> {
    let n = model.coordinates.len();
    let dims = dims(model);
    let t0 = std::time::Instant::now();
    let der = derive(model, Mode::Folded(cfg))?;
    let t1 = std::time::Instant::now();
    let (body, ops, form, gravity_form) = variant_body(model, &der, Outputs::All)?;
    let (mass_body, mass_ops, _, _) = variant_body(model, &der, Outputs::MassMatrix)?;
    let (derive_seconds, optimize_seconds) = ((t1 - t0).as_secs_f64(), t1.elapsed().as_secs_f64());
    let module = format_ident!("{}", cfg.name);
    let mass_ops_tokens = mass_ops.tokens();
    let ty = camel(&cfg.name);
    let ops_tokens = ops.tokens();
    let doc = format!(
        "Configuration `{}` ({}): parameter values folded in. Fused evaluation: {} operations \
         ({} additions, {} multiplications, {} inversions, {} square roots and calls).",
        cfg.name,
        cfg.description,
        ops.total(),
        ops.additions,
        ops.multiplications,
        ops.inversions,
        ops.function_calls
    );
    let heading = section(&format!("Configuration `{}`: every parameter folded in as a constant.", cfg.name));
    let tokens = quote! {
        #heading
        #[doc = #doc]
        pub mod #module {
            use super::*;
            /// Operation count of [`evaluate`].
            pub const OPERATIONS: crate::specs::prelude::OperationCount = #ops_tokens;
            /// The folded evaluator as a [`KinematicModel`](crate::specs::prelude::KinematicModel).
            #[derive(Debug, Clone, Copy, Default)]
            pub struct #ty;
            impl crate::specs::prelude::KinematicModel<#dims> for #ty {
                fn evaluate(&self, q: &nalgebra::SVector<f64, #n>, out: &mut Output) -> Result<(), crate::specs::prelude::KinematicsError> {
                    evaluate(q, out)
                }
            }
            /// B, ∂B/∂q, gravity, link lengths and gradients, point positions and
            /// Jacobians at `q` \[rad\], written into `out`. Does not allocate.
            pub fn evaluate(q: &nalgebra::SVector<f64, #n>, out: &mut Output) -> Result<(), crate::specs::prelude::KinematicsError> {
                #body
            }
            /// Operation count of [`mass_matrix_and_derivatives`].
            pub const MASS_MATRIX_OPERATIONS: crate::specs::prelude::OperationCount = #mass_ops_tokens;
            /// B(q) and ∂B/∂qₖ (indexed `[k]`) only, at `q` \[rad\]: the part of
            /// [`evaluate`] an energy or inertia computation needs. Does not allocate.
            pub fn mass_matrix_and_derivatives(
                q: &nalgebra::SVector<f64, #n>,
                mass_matrix: &mut nalgebra::SMatrix<f64, #n, #n>,
                dmass_dq: &mut [nalgebra::SMatrix<f64, #n, #n>; #n],
            ) -> Result<(), crate::specs::prelude::KinematicsError> {
                #mass_body
            }
        }
    };
    let summary = VariantSummary {
        mass_matrix_ops: Some(mass_ops),
        ..VariantSummary::of(&cfg.name, &der, ops, form, gravity_form, (derive_seconds, optimize_seconds))
    };
    Ok((tokens, summary))
}

/// A range bound as a literal: infinities and the smallest positive number by name.
fn bound(v: f64) -> TokenStream {
    if v == f64::INFINITY {
        quote!(f64::INFINITY)
    } else if v == f64::NEG_INFINITY {
        quote!(f64::NEG_INFINITY)
    } else if v == f64::MIN_POSITIVE {
        quote!(f64::MIN_POSITIVE)
    } else {
        lit(v)
    }
}

/// `N, L, P` of the spec's `Kinematics` type.
fn dims(model: &Model) -> TokenStream {
    let (n, nl, np) = (model.coordinates.len(), model.links.len(), model.points.len());
    quote!(#n, #nl, #np)
}

/// The parametric module, and its summary.
fn parametric_module(model: &Model) -> Result<(TokenStream, VariantSummary), CodegenError> {
    let (n, npar) = (model.coordinates.len(), model.parameters.len());
    let dims = dims(model);
    let t0 = std::time::Instant::now();
    let der = derive(model, Mode::Parametric)?;
    let t1 = std::time::Instant::now();
    let (body, ops, form, gravity_form) = variant_body(model, &der, Outputs::All)?;
    let (statics_body, statics_ops, _, _) = variant_body(model, &der, Outputs::Statics)?;
    let statics_ops_tokens = statics_ops.tokens();
    let (momentum_body, momentum_ops, _, _) = variant_body(model, &der, Outputs::Momentum)?;
    let momentum_ops_tokens = momentum_ops.tokens();
    let (derive_seconds, optimize_seconds) = ((t1 - t0).as_secs_f64(), t1.elapsed().as_secs_f64());
    let par_names: Vec<Ident> = model.parameters.iter().map(|p| format_ident!("par_{}", p.name)).collect();
    let par_idx: Vec<usize> = (0..npar).collect();
    let derived: Vec<TokenStream> = der
        .derived
        .iter()
        .enumerate()
        .map(|(k, d)| {
            let id = format_ident!("derived_{}", k);
            let src = d.expr.to_rust(&|n| format!("par_{n}"));
            let e: syn::Expr = syn::parse_str(&src).expect("printed expression parses");
            quote!(let #id: f64 = #e;)
        })
        .collect();
    let ops_tokens = ops.tokens();
    let doc = format!(
        "Every parameter an input at run time (the thesis DLL's 39-input form). Fused evaluation: {} operations \
         ({} additions, {} multiplications, {} inversions, {} square roots and calls), plus {} derived quantities.",
        ops.total(),
        ops.additions,
        ops.multiplications,
        ops.inversions,
        ops.function_calls,
        der.derived.len()
    );
    let heading = section("The parametric variant: every parameter an input at run time.");
    let inputs_section = section("The parameters, and the quantities derived from them before the symbolic part.");
    // The parameters from `params` and the derived quantities: every parametric function's start.
    let prologue = quote! {
        #inputs_section
        #(let #par_names: f64 = params[#par_idx];)*
        #(#derived)*
    };
    let tokens = quote! {
        #heading
        #[doc = #doc]
        pub mod parametric {
            use super::*;
            /// Operation count of [`evaluate`] (derived quantities excluded).
            pub const OPERATIONS: crate::specs::prelude::OperationCount = #ops_tokens;
            /// The parametric evaluator with its parameter values, by [`PARAMETERS`] index.
            #[derive(Debug, Clone, Copy)]
            pub struct Parametric {
                /// Parameter values \[SI\], in [`PARAMETERS`] order.
                pub values: [f64; #npar],
            }
            impl crate::specs::prelude::KinematicModel<#dims> for Parametric {
                fn evaluate(&self, q: &nalgebra::SVector<f64, #n>, out: &mut Output) -> Result<(), crate::specs::prelude::KinematicsError> {
                    evaluate(q, &self.values, out)
                }
            }
            /// As the folded `evaluate`, with parameter values from `params` \[SI\], in [`PARAMETERS`] order.
            pub fn evaluate(q: &nalgebra::SVector<f64, #n>, params: &[f64; #npar], out: &mut Output) -> Result<(), crate::specs::prelude::KinematicsError> {
                #prologue
                #body
            }
            /// Operation count of [`statics`] (derived quantities excluded).
            pub const STATICS_OPERATIONS: crate::specs::prelude::OperationCount = #statics_ops_tokens;
            /// What statics need, at `q` \[rad\] with parameter values `params`, written
            /// into `out`: the gravity force, the link lengths and their gradients, the
            /// point positions, and the first mass moment Σ m r \[kg m\] (world frame) and
            /// total mass \[kg\] of every body, link and point mass (the weight's moment on
            /// the base). Leaves `out`'s other fields as they were. Does not allocate.
            pub fn statics(
                q: &nalgebra::SVector<f64, #n>,
                params: &[f64; #npar],
                out: &mut crate::specs::prelude::Statics<#dims>,
            ) -> Result<(), crate::specs::prelude::KinematicsError> {
                #prologue
                #statics_body
            }
            /// Operation count of [`momentum`] (derived quantities excluded).
            pub const MOMENTUM_OPERATIONS: crate::specs::prelude::OperationCount = #momentum_ops_tokens;
            /// The momentum matrix A(q) and its derivatives ∂A/∂qₖ at `q` \[rad\] with
            /// parameter values `params`, with the first mass moment Σ m r \[kg m\] and the
            /// total mass \[kg\], written into `out`: the linear momentum of every body,
            /// link and point mass is A\[0..3\] q̇, their angular momentum about the world
            /// origin A\[3..6\] q̇ (world frame; the drive inertias' spin left out). Does not
            /// allocate.
            pub fn momentum(
                q: &nalgebra::SVector<f64, #n>,
                params: &[f64; #npar],
                out: &mut crate::specs::prelude::Momentum<#n>,
            ) -> Result<(), crate::specs::prelude::KinematicsError> {
                #prologue
                #momentum_body
            }
        }
    };
    let summary = VariantSummary::of("parametric", &der, ops, form, gravity_form, (derive_seconds, optimize_seconds));
    Ok((tokens, summary))
}

/// What the spec declares, as constants: dimensions, parameters, configurations with
/// their values, ranges and strokes, and `SPEC`.
fn metadata_items(model: &Model) -> TokenStream {
    let n = model.coordinates.len();
    let (nl, np, npar) = (model.links.len(), model.points.len(), model.parameters.len());
    let dims = dims(model);
    let coords = str_list(model.coordinates.iter().map(|c| c.name.as_str()));
    let links = str_list(model.links.iter().map(|l| l.name.as_str()));
    let points = str_list(model.points.iter().map(|p| p.name.as_str()));
    let params = model.parameters.iter().map(|p| {
        let (name, unit, desc) = (&p.name, &p.unit, &p.description);
        let (lo, hi) = (bound(p.range[0]), bound(p.range[1]));
        quote!(crate::specs::prelude::ParameterInfo { name: #name, unit: #unit, description: #desc, range: [#lo, #hi] })
    });
    let configs = model.configurations.iter().map(|c| {
        let (name, desc) = (&c.name, &c.description);
        let values = c.values.iter().map(|v| lit(*v));
        let ranges = c.ranges.iter().map(|[a, b]| {
            let (a, b) = (lit(*a), lit(*b));
            quote!([#a, #b])
        });
        let strokes = model.links.iter().map(|l| match &l.stroke {
            Some([lo, hi]) => {
                let (a, b) = (lit(c.eval(model, lo)), lit(c.eval(model, hi)));
                quote!(Some([#a, #b]))
            }
            None => quote!(None),
        });
        quote! {
            crate::specs::prelude::ConfigurationInfo {
                name: #name, description: #desc,
                values: &[#(#values),*],
                ranges: &[#(#ranges),*],
                strokes: &[#(#strokes),*],
            }
        }
    });
    let (name, file, hash, description) = (&model.name, &model.file, &model.hash, &model.description);
    let heading = section("What the spec declares: dimensions, parameters, configurations.");
    quote! {
        #heading
        /// Number of generalized coordinates.
        pub const NQ: usize = #n;
        /// Number of links.
        pub const NL: usize = #nl;
        /// Number of named points.
        pub const NP: usize = #np;
        /// Number of parameters.
        pub const NPARAM: usize = #npar;
        /// The fused kinematics output of this spec.
        pub type Output = crate::specs::prelude::Kinematics<#dims>;
        /// Parameters, in the order of the parametric variant's inputs.
        pub const PARAMETERS: &[crate::specs::prelude::ParameterInfo] = &[#(#params),*];
        /// What the spec declares.
        pub const SPEC: crate::specs::prelude::SpecInfo = crate::specs::prelude::SpecInfo {
            name: #name,
            file: #file,
            sha256: #hash,
            description: #description,
            coordinates: #coords,
            links: #links,
            points: #points,
            parameters: PARAMETERS,
            configurations: &[#(#configs),*],
        };
    }
}

/// The folded evaluations by configuration name, and the drive inertias reflected onto
/// each link's length rate as a function of the parameters.
fn dispatch_items(model: &Model) -> TokenStream {
    let n = model.coordinates.len();
    let (nl, npar) = (model.links.len(), model.parameters.len());
    let arms = model.configurations.iter().map(|c| {
        let (name, module) = (&c.name, format_ident!("{}", c.name));
        quote!(#name => Some(#module::evaluate),)
    });
    let link_drive = (0..nl).map(|j| {
        let terms: Vec<TokenStream> = model
            .drive_inertias
            .iter()
            .filter(|d| matches!(d.target, crate::model::DriveTarget::Link(l) if l == j))
            .map(|d| {
                let src = d
                    .inertia
                    .to_rust(&|name| format!("params[{}]", model.parameter_index(name).expect("resolved parameter")));
                let e: syn::Expr = syn::parse_str(&src).expect("printed expression parses");
                quote!((#e))
            })
            .collect();
        if terms.is_empty() {
            quote!(0.0_f64)
        } else {
            quote!(#(#terms)+*)
        }
    });
    let heading = section("Drive inertias and the folded evaluations by name.");
    quote! {
        #heading
        /// Drive inertia reflected onto each link's length rate \[kg\] (the spec's
        /// `drive_inertia` entries on links), for parameter values `params` \[SI\].
        pub fn link_drive_inertias(params: &[f64; #npar]) -> [f64; #nl] {
            [#(#link_drive),*]
        }
        /// Signature of a folded evaluation.
        pub type FoldedFn = fn(&nalgebra::SVector<f64, #n>, &mut Output) -> Result<(), crate::specs::prelude::KinematicsError>;
        /// The folded evaluation of a configuration, by name.
        pub fn folded(configuration: &str) -> Option<FoldedFn> {
            match configuration {
                #(#arms)*
                _ => None,
            }
        }
    }
}

/// The file header: generator, spec, its hash, "do not edit", the operation counts.
fn header(model: &Model, summaries: &[VariantSummary]) -> String {
    let mut header = String::new();
    header.push_str(&format!(
        "// @generated by knuckle-codegen {} from `{}` (sha256 {}).\n// Do not edit: change the spec and rebuild.\n//\n",
        env!("CARGO_PKG_VERSION"),
        model.file,
        model.hash
    ));
    header.push_str(
        "// Operation counts of the fused evaluation (additions, multiplications, inversions, calls; total):\n",
    );
    for s in summaries {
        header.push_str(&format!(
            "//   {:<12} {:>5} {:>5} {:>4} {:>3}; {:>5} total; {} of {} outputs exactly zero; B in {}; gravity in {}\n",
            s.module,
            s.ops.additions,
            s.ops.multiplications,
            s.ops.inversions,
            s.ops.function_calls,
            s.ops.total(),
            s.zero_outputs,
            s.outputs,
            s.mass_form.describe(),
            s.gravity_form.name()
        ));
    }
    for s in summaries {
        if let Some(m) = &s.mass_matrix_ops {
            header.push_str(&format!(
                "//   {:<12} {:>5} {:>5} {:>4} {:>3}; {:>5} total (mass_matrix_and_derivatives)\n",
                s.module,
                m.additions,
                m.multiplications,
                m.inversions,
                m.function_calls,
                m.total()
            ));
        }
    }
    header.push('\n');
    header
}

/// Generates the Rust module of one spec: its names, metadata, one folded module per
/// configuration and one parametric module. Returns the formatted source and a summary
/// per variant.
pub fn generate(model: &Model) -> Result<(String, Vec<VariantSummary>), CodegenError> {
    let mut items = Vec::new();
    let mut summaries = Vec::new();
    for cfg in &model.configurations {
        let (tokens, summary) = folded_module(model, cfg)?;
        items.push(tokens);
        summaries.push(summary);
    }
    let (tokens, summary) = parametric_module(model)?;
    items.push(tokens);
    summaries.push(summary);
    let (names, dispatch, metadata) = (name_items(model), dispatch_items(model), metadata_items(model));
    let tokens = quote! {
        #names
        #dispatch
        #metadata
        #(#items)*
    };
    let text = tokens.to_string();
    let file_ast: syn::File = syn::parse_str(&text).map_err(|e| {
        let dump = std::env::temp_dir().join(format!("knuckle-codegen-{}.rs.txt", model.name));
        let _ = std::fs::write(&dump, &text);
        CodegenError::Emission {
            file: model.file.clone(),
            message: format!("{e} (unformatted output left in {})", dump.display()),
        }
    })?;
    let body = section_comments(&prettyplease::unparse(&file_ast));
    Ok((header(model, &summaries) + body.as_str(), summaries))
}
