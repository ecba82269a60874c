//! The listings: `knuckle scenarios`, `knuckle studies` and `knuckle parameters`.

use super::{unknown_configuration, CliError};
use crate::spec::crane;

/// Lists the built-in scenarios, a line each.
pub fn scenarios_command() -> String {
    crate::scenario::Scenario::list().iter().map(|(name, description)| format!("{name:<18} {description}\n")).collect()
}

/// Arguments of `knuckle parameters`.
#[derive(clap::Args, Debug, Clone)]
pub struct ParametersArgs {
    /// Configuration whose spec values to show (long or short).
    #[arg(long, default_value = "long")]
    pub config: String,
}

/// Lists every parameter a simulation takes, by the name `--set` and scenario files use:
/// the spec's (appendix E.1) with the configuration's values, then the drive and
/// controller table, each with its unit, admissible range and meaning.
pub fn parameters_command(args: &ParametersArgs) -> Result<String, CliError> {
    let spec = crane().info;
    let cfg = spec.configuration(&args.config).ok_or_else(|| unknown_configuration(spec, &args.config))?;
    let mut out = format!("spec parameters (knuckle_boom, configuration {}):\n", args.config);
    let range = crate::kinematics::range_text;
    for (p, v) in spec.parameters.iter().zip(cfg.values) {
        out.push_str(&format!(
            "  {:<12} {:>14} {:<9} {:<18} {}\n",
            p.name,
            format!("{v}"),
            p.unit,
            range(p.range),
            p.description
        ));
    }
    out.push_str("drive and controller parameters:\n");
    for p in &crate::sim::parameters::DRIVE_PARAMETERS {
        out.push_str(&format!(
            "  {:<12} {:>14} {:<9} {:<18} {}\n",
            p.name,
            format!("{}", p.default),
            p.unit,
            range(p.range),
            p.description
        ));
    }
    Ok(out)
}

/// Lists the built-in studies, a line each.
pub fn studies_command() -> String {
    crate::study::Study::list().iter().map(|(name, description)| format!("{name:<14} {description}\n")).collect()
}
