//! The generated modules' items: names and indices, the folded and the parametric
//! module, the metadata and the dispatch over configurations.

use super::*;

pub(super) fn str_list<'a>(items: impl Iterator<Item = &'a str>) -> TokenStream {
    let items: Vec<&str> = items.collect();
    quote!(&[#(#items),*])
}

pub(super) fn camel(name: &str) -> Ident {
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
pub(super) fn name_items(model: &Model) -> TokenStream {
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
pub(super) fn folded_module(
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
pub(super) fn bound(v: f64) -> TokenStream {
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
pub(super) fn dims(model: &Model) -> TokenStream {
    let (n, nl, np) = (model.coordinates.len(), model.links.len(), model.points.len());
    quote!(#n, #nl, #np)
}

/// The parametric module, and its summary.
pub(super) fn parametric_module(model: &Model) -> Result<(TokenStream, VariantSummary), CodegenError> {
    let (n, npar) = (model.coordinates.len(), model.parameters.len());
    let dims = dims(model);
    let t0 = std::time::Instant::now();
    let der = derive(model, Mode::Parametric)?;
    let t1 = std::time::Instant::now();
    let (body, ops, form, gravity_form) = variant_body(model, &der, Outputs::All)?;
    let (derive_seconds, optimize_seconds) = ((t1 - t0).as_secs_f64(), t1.elapsed().as_secs_f64());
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
    let prologue = parametric_prologue(model, &der);
    let statics = companion_function(
        model,
        &der,
        Outputs::Statics,
        &prologue,
        quote!(crate::specs::prelude::Statics<#dims>),
        &[
            " What statics need, at `q` \\[rad\\] with parameter values `params`, written",
            " into `out`: the gravity force, the link lengths and their gradients, the",
            " point positions, and the first mass moment Σ m r \\[kg m\\] (world frame) and",
            " total mass \\[kg\\] of every body, link and point mass (the weight's moment on",
            " the base). Leaves `out`'s other fields as they were. Does not allocate.",
        ],
    )?;
    let momentum = companion_function(
        model,
        &der,
        Outputs::Momentum,
        &prologue,
        quote!(crate::specs::prelude::Momentum<#n>),
        &[
            " The momentum matrix A(q) and its derivatives ∂A/∂qₖ at `q` \\[rad\\] with",
            " parameter values `params`, with the first mass moment Σ m r \\[kg m\\] and the",
            " total mass \\[kg\\], written into `out`: the linear momentum of every body,",
            " link and point mass is A\\[0..3\\] q̇, their angular momentum about the world",
            " origin A\\[3..6\\] q̇ (world frame; the drive inertias' spin left out). Does not",
            " allocate.",
        ],
    )?;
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
            #statics
            #momentum
        }
    };
    let summary = VariantSummary::of("parametric", &der, ops, form, gravity_form, (derive_seconds, optimize_seconds));
    Ok((tokens, summary))
}

/// A companion of the parametric evaluation that computes `part` only (statics,
/// momentum): its operation count `<NAME>_OPERATIONS`, then `name(q, params, out)` with
/// `doc` (one string per line), the output type `out`, and the parametric prologue.
fn companion_function(
    model: &Model,
    der: &Derivation,
    part: Outputs,
    prologue: &TokenStream,
    out: TokenStream,
    doc: &[&str],
) -> Result<TokenStream, CodegenError> {
    let (n, npar) = (model.coordinates.len(), model.parameters.len());
    let (body, ops, _, _) = variant_body(model, der, part)?;
    let ops = ops.tokens();
    let name = match part {
        Outputs::Statics => "statics",
        Outputs::Momentum => "momentum",
        Outputs::All | Outputs::MassMatrix => unreachable!("a companion is statics or momentum"),
    };
    let ops_doc = format!(" Operation count of [`{name}`] (derived quantities excluded).");
    let ops_name = format_ident!("{}_OPERATIONS", name.to_uppercase());
    let name = format_ident!("{name}");
    Ok(quote! {
        #[doc = #ops_doc]
        pub const #ops_name: crate::specs::prelude::OperationCount = #ops;
        #(#[doc = #doc])*
        pub fn #name(
            q: &nalgebra::SVector<f64, #n>,
            params: &[f64; #npar],
            out: &mut #out,
        ) -> Result<(), crate::specs::prelude::KinematicsError> {
            #prologue
            #body
        }
    })
}

/// The start of every parametric function: the parameters from `params` and the
/// quantities derived from them before the symbolic part.
fn parametric_prologue(model: &Model, der: &Derivation) -> TokenStream {
    let par_names: Vec<Ident> = model.parameters.iter().map(|p| format_ident!("par_{}", p.name)).collect();
    let par_idx: Vec<usize> = (0..model.parameters.len()).collect();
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
    let inputs_section = section("The parameters, and the quantities derived from them before the symbolic part.");
    quote! {
        #inputs_section
        #(let #par_names: f64 = params[#par_idx];)*
        #(#derived)*
    }
}

/// What the spec declares, as constants: dimensions, parameters, configurations with
/// their values, ranges and strokes, and `SPEC`.
pub(super) fn metadata_items(model: &Model) -> TokenStream {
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
pub(super) fn dispatch_items(model: &Model) -> TokenStream {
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
