//! Each stage of a generated function optimised by Symbolica (Horner schemes, common
//! subexpressions) and turned into Rust statements; the mass-matrix and gravity forms
//! chosen by their operation counts.

use super::*;

pub(super) struct Stage {
    pub(super) statements: Vec<TokenStream>,
    pub(super) outputs: Vec<TokenStream>,
    pub(super) ops: OpCount,
}

/// Horner schemes the optimizer tries for an emitted evaluator.
pub(super) const HORNER_ITERATIONS: usize = 50;
/// Horner schemes tried when only comparing the forms of B (the ranking rarely changes,
/// and the comparisons are most of the optimizer's time).
pub(super) const RANKING_HORNER_ITERATIONS: usize = 10;

pub(super) fn lit(v: f64) -> TokenStream {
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
pub(super) fn stage(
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
pub(super) fn join(mut terms: impl Iterator<Item = TokenStream>, op: TokenStream) -> TokenStream {
    let mut out = terms.next().unwrap_or_else(|| quote!(0.0_f64));
    for t in terms {
        out = quote!(#out #op #t);
    }
    out
}

pub(super) fn input_tokens(model: &Model, der: &Derivation, inputs: &[Input]) -> Vec<TokenStream> {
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
            Input::Position(k) => {
                let id = format_ident!("q_{}", model.coordinates[*k].name);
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
pub(super) fn form_block(form: MassForm, der: &Derivation, normal: &[Atom]) -> Vec<Atom> {
    match form {
        MassForm::Normal => normal.to_vec(),
        MassForm::Structured => der.structured_mass.clone(),
        MassForm::Link => der.link_mass.clone(),
        MassForm::LinkStructured => der.link_structured_mass.clone(),
    }
}

/// Which outputs a generated function computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Outputs {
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
pub(super) fn section(title: &str) -> TokenStream {
    quote!(__section!(#title);)
}

/// Turns the [`section`] markers of formatted code (on one line, or broken over
/// several by the formatter) into comment lines.
pub(super) fn section_comments(code: &str) -> String {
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
pub(super) struct Stages {
    pub(super) lengths: Stage,
    pub(super) link_quantities: Stage,
    /// Stage 2's atoms and the link quantities' symbols.
    pub(super) atoms: Vec<Atom>,
    /// Their Rust expressions.
    pub(super) inputs: Vec<TokenStream>,
}

impl Stages {
    pub(super) fn new(model: &Model, der: &Derivation) -> Result<Stages, CodegenError> {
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
    pub(super) fn operations(&self, file: &str, exprs: &[Atom]) -> Result<usize, CodegenError> {
        Ok(stage(file, exprs, &self.atoms, &self.inputs, "", RANKING_HORNER_ITERATIONS)?.ops.total())
    }
}

/// The outputs `wanted` with each entry of B (and its derivatives) in its cheapest form
/// ([`crate::forms`]): the expanded normal form is short where few terms survive the
/// expansion; the structured form where squares of long sums, such as a slew inertia
/// Σ m y², would expand into many; the link forms where a link's unit vector and rates,
/// as variables, keep |u| = 1 exact and the powers of 1/ℓ out.
pub(super) fn choose_mass_forms(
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
pub(super) fn choose_gravity_form(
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
