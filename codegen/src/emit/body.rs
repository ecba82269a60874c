//! A variant's function bodies (the stages in order) and the statements that store
//! each output part in the caller's arrays.

use super::*;

/// The body of one variant's fused evaluation (or of its mass-matrix part), its
/// operations and the forms it was built from.
pub(super) fn variant_body(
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
pub(super) fn body_tokens(
    model: &Model,
    der: &Derivation,
    part: Outputs,
    [s1, sb, s2]: [&Stage; 3],
    layout: Layout,
) -> TokenStream {
    let trig = model.coordinates.iter().enumerate().map(|(k, c)| match c.kind {
        crate::model::CoordinateKind::Rotation => {
            let (s, co) = (format_ident!("sin_{}", c.name), format_ident!("cos_{}", c.name));
            quote!(let (#s, #co) = crate::specs::prelude::sin_cos(q[#k]);)
        }
        crate::model::CoordinateKind::Translation => {
            let x = format_ident!("q_{}", c.name);
            quote!(let #x = q[#k];)
        }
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
pub(super) fn store_tokens(part: Outputs, v: &[TokenStream], layout: Layout) -> Vec<TokenStream> {
    let n = layout.n;
    let (b, db) = match part {
        Outputs::All => (quote!(out.mass_matrix), quote!(out.dmass_dq)),
        Outputs::MassMatrix | Outputs::Statics | Outputs::Momentum => (quote!(mass_matrix), quote!(dmass_dq)),
    };
    let mut stores = Vec::new();
    if part == Outputs::Momentum {
        return momentum_stores(v, layout);
    }
    if part == Outputs::Statics {
        return statics_stores(v, layout);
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

/// The momentum variant's stores: the momentum matrix A(q) and its derivatives, then
/// the mass moment and the total mass.
fn momentum_stores(v: &[TokenStream], layout: Layout) -> Vec<TokenStream> {
    let n = layout.n;
    let mut stores = Vec::new();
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
    stores.extend(mass_stores(v, layout));
    stores
}

/// The statics variant's stores: gravity and the link gradients, the points'
/// positions, then the mass moment and the total mass.
fn statics_stores(v: &[TokenStream], layout: Layout) -> Vec<TokenStream> {
    let n = layout.n;
    let mut stores = Vec::new();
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
    stores.extend(mass_stores(v, layout));
    stores
}

/// The stores of the mass moment and the total mass (statics and momentum).
fn mass_stores(v: &[TokenStream], layout: Layout) -> Vec<TokenStream> {
    let mut stores: Vec<TokenStream> = (0..3)
        .map(|r| {
            let x = &v[layout.mass_moment() + r];
            quote!(out.mass_moment[#r] = #x;)
        })
        .collect();
    let m = &v[layout.total_mass()];
    stores.push(quote!(out.total_mass = #m;));
    stores
}
