//! `knuckle kinematics`: the generated kinematics of one spec at one pose, as text or
//! JSON (degrees only in `--q-deg` and the labelled text).

use nalgebra::DMatrix;
use serde_json::json;

use super::{parse_overrides, unknown_configuration, CliError};
use crate::kinematics::registry::{self, AnyKinematics, SpecEntry, Variant};
use crate::kinematics::SpecInfo;
use crate::naming::closest;

/// Arguments of `knuckle kinematics`.
#[derive(clap::Args, Debug, Clone)]
#[command(group(clap::ArgGroup::new("pose").required(true).args(["q_deg", "q"])))]
pub struct KinematicsArgs {
    /// Spec, by file stem in kinematics-spec/.
    #[arg(long, default_value = "knuckle_boom")]
    pub spec: String,
    /// Configuration of the spec (knuckle_boom: long or short).
    #[arg(long, default_value = "long")]
    pub config: String,
    /// Pose in degrees, comma-separated, for example 0,45,-57 (a translation coordinate,
    /// such as a floating platform's surge, in metres).
    #[arg(long, value_name = "DEG,DEG,...", allow_hyphen_values = true)]
    pub q_deg: Option<String>,
    /// Pose in radians (translations in metres), comma-separated.
    #[arg(long, value_name = "RAD,RAD,...", allow_hyphen_values = true)]
    pub q: Option<String>,
    /// Override a parameter (SI units), for example --set L1=3.0; repeatable.
    /// Routes the evaluation through the parametric module.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Print JSON (SI units, radians, matrices as arrays of rows) instead of text.
    #[arg(long)]
    pub json: bool,
}

fn parse_list(text: &str, what: &str, n: usize) -> Result<Vec<f64>, CliError> {
    let values: Result<Vec<f64>, _> = text.split(',').map(|v| v.trim().parse::<f64>()).collect();
    let values = values
        .map_err(|_| CliError::BadArgument(format!("{what}: `{text}` is not a comma-separated list of numbers")))?;
    if values.len() != n {
        return Err(CliError::BadArgument(format!("{what}: expected {n} values, got {}", values.len())));
    }
    if let Some(v) = values.iter().find(|v| !v.is_finite()) {
        return Err(CliError::BadArgument(format!("{what}: {v} is not finite")));
    }
    Ok(values)
}

/// Parameter values of `config` with the `--set` overrides applied.
pub fn parameter_values(spec: &SpecInfo, config: &str, sets: &[String]) -> Result<Vec<f64>, CliError> {
    let cfg = spec.configuration(config).ok_or_else(|| unknown_configuration(spec, config))?;
    let mut values = cfg.values.to_vec();
    for (name, v) in parse_overrides(sets)? {
        let i = spec.parameter_index(&name).ok_or_else(|| CliError::UnknownParameter {
            suggestions: closest(&name, spec.parameters.iter().map(|p| p.name)),
            name,
        })?;
        values[i] = v;
    }
    // The same check of the spec's parameters `simulate` makes.
    spec.check_values(&values)
        .map_err(|e| CliError::BadArgument(format!("--set {}={}: {e}", e.name, crate::naming::number(e.value))))?;
    Ok(values)
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows()).map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect()).collect()
}

fn text_matrix(out: &mut String, title: &str, m: &DMatrix<f64>) {
    out.push_str(title);
    out.push('\n');
    for i in 0..m.nrows() {
        out.push_str("  ");
        for j in 0..m.ncols() {
            out.push_str(&format!("{:>15.6e}", m[(i, j)]));
        }
        out.push('\n');
    }
}

/// Whether every value of a fused evaluation is finite: no `inf` or `NaN` is ever
/// printed as a result.
fn all_finite(k: &AnyKinematics) -> bool {
    let finite = |s: &[f64]| s.iter().all(|v| v.is_finite());
    finite(k.mass_matrix.as_slice())
        && k.dmass_dq.iter().all(|m| finite(m.as_slice()))
        && finite(k.gravity.as_slice())
        && k.potential_energy.is_finite()
        && finite(k.link_lengths.as_slice())
        && finite(k.link_length_gradients.as_slice())
        && k.link_length_hessians.iter().all(|m| finite(m.as_slice()))
        && k.point_positions.iter().all(|p| finite(p.as_slice()))
        && k.point_jacobians.iter().all(|j| finite(j.as_slice()))
}

/// Evaluates and reports one pose of one spec.
pub fn report(entry: &SpecEntry, args: &KinematicsArgs) -> Result<String, CliError> {
    let spec = entry.info;
    let values = parameter_values(spec, &args.config, &args.set)?;
    let q = pose(entry, args)?;
    let (variant, name) = if args.set.is_empty() {
        (Variant::Folded(&args.config), "folded")
    } else {
        (Variant::Parametric(&values), "parametric")
    };
    let k = (entry.evaluate_any)(variant, &q).expect("a pose of the spec's length, a configuration of the spec")?;
    let variant = name;
    k.check_links(spec.links)?;
    if !all_finite(&k) {
        return Err(CliError::BadArgument(
            "the kinematics are not finite at this pose with these parameters (a link or a parameter degenerates)"
                .into(),
        ));
    }
    if k.mass_matrix.clone().cholesky().is_none() {
        return Err(CliError::NotPositiveDefinite);
    }
    let tip = spec.point_index("tip");
    if args.json {
        let mut v = json!({
            "spec": spec.name,
            "configuration": args.config,
            "variant": variant,
            "coordinates": spec.coordinates,
            "coordinate_units": entry.coordinate_units,
            "q": q.as_slice(),
            "mass_matrix": rows(&k.mass_matrix),
            "dmass_dq": k.dmass_dq.iter().map(rows).collect::<Vec<_>>(),
            "gravity": k.gravity.as_slice(),
            "potential_energy": k.potential_energy,
            "links": spec.links,
            "link_lengths": k.link_lengths.as_slice(),
            "link_length_gradients": rows(&k.link_length_gradients),
        });
        if let Some(t) = tip {
            v["tip"] = json!(k.point_positions[t].as_slice());
            v["tip_jacobian"] = json!(rows(&k.point_jacobians[t]));
        }
        return Ok(serde_json::to_string_pretty(&v).expect("JSON of numbers") + "\n");
    }
    Ok(text(entry, args, variant, &q, &k))
}

/// The pose of `--q-deg` (degrees for the rotations, metres for a translation) or `--q` (SI).
fn pose(entry: &SpecEntry, args: &KinematicsArgs) -> Result<Vec<f64>, CliError> {
    let n = entry.info.coordinates.len();
    match (&args.q_deg, &args.q) {
        (Some(d), _) => Ok(parse_list(d, "--q-deg", n)?
            .iter()
            .zip(entry.coordinate_units)
            .map(|(v, &unit)| if unit == "rad" { v.to_radians() } else { *v })
            .collect()),
        (None, Some(r)) => parse_list(r, "--q", n),
        (None, None) => Err(CliError::BadArgument("give the pose with --q-deg or --q".into())),
    }
}

/// The text report of `k`, the kinematics of `entry` at pose `q` in `variant`. With a
/// translation coordinate the units of B's entries, ∂B/∂q and τ_g follow the
/// coordinates' (kg, kg m or kg m²; N or N m).
fn text(entry: &SpecEntry, args: &KinematicsArgs, variant: &str, q: &[f64], k: &AnyKinematics) -> String {
    let (spec, n) = (entry.info, entry.info.coordinates.len());
    let mixed = entry.coordinate_units.contains(&"m");
    let unit = |rotational: &'static str| if mixed { "SI, by the coordinates' units" } else { rotational };
    let tip = spec.point_index("tip");
    let mut out = String::new();
    out.push_str(&format!(
        "knuckle kinematics: spec {}, configuration {}, {} variant{}\n",
        spec.name,
        args.config,
        variant,
        if args.set.is_empty() { String::new() } else { format!(" ({})", args.set.join(", ")) }
    ));
    out.push_str("pose:\n");
    for (i, name) in spec.coordinates.iter().enumerate() {
        if entry.coordinate_units[i] == "m" {
            out.push_str(&format!("  {name:<8} = {:>10.6} m\n", q[i]));
            continue;
        }
        out.push_str(&format!("  {name:<8} = {:>10.4} deg = {:>10.6} rad\n", q[i].to_degrees(), q[i]));
    }
    out.push('\n');
    text_matrix(&mut out, &format!("mass matrix B(q) [{}]:", unit("kg m^2")), &k.mass_matrix);
    for (i, name) in spec.coordinates.iter().enumerate() {
        let label = format!("dB/d{name} [{}] (index [k={i}][i][j]):", unit("kg m^2/rad"));
        text_matrix(&mut out, &label, &k.dmass_dq[i]);
    }
    out.push_str(&format!("gravity force tau_g = -dV/dq [{}]:\n", unit("N m")));
    for (i, name) in spec.coordinates.iter().enumerate() {
        out.push_str(&format!("  {name:<8} {:>15.6e}\n", k.gravity[i]));
    }
    out.push_str(&format!("potential energy V [J]: {:.6e}\n", k.potential_energy));
    out.push_str(&format!("link lengths [m] and gradients dl/dq [{}]:\n", unit("m/rad")));
    for (j, name) in spec.links.iter().enumerate() {
        out.push_str(&format!("  {name:<16} {:>10.6}   [", k.link_lengths[j]));
        for i in 0..n {
            out.push_str(&format!("{:>13.6e}", k.link_length_gradients[(j, i)]));
        }
        out.push_str(" ]\n");
    }
    if let Some(t) = tip {
        let p = &k.point_positions[t];
        out.push_str(&format!("tip position [m]: x {:.6}  y {:.6}  z {:.6}\n", p.x, p.y, p.z));
        text_matrix(&mut out, &format!("tip Jacobian d(tip)/dq [{}]:", unit("m/rad")), &k.point_jacobians[t]);
    }
    out
}

/// Runs `knuckle kinematics` and returns its report.
pub fn kinematics_command(args: &KinematicsArgs) -> Result<String, CliError> {
    let entry = registry::spec(&args.spec)
        .ok_or_else(|| CliError::UnknownSpec { name: args.spec.clone(), known: registry::names().join(", ") })?;
    report(entry, args)
}
