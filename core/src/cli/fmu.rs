//! `knuckle fmu`: the FMI 2.0 co-simulation archive.

use super::{unknown_configuration, CliError};
use crate::spec::{crane, Configuration};

/// Arguments of `knuckle fmu`.
#[derive(clap::Args, Debug, Clone)]
pub struct FmuArgs {
    /// Configuration the parameters start at (long or short); `configuration` stays a
    /// parameter of the FMU.
    #[arg(long, default_value = "short")]
    pub config: String,
    /// The archive to write.
    #[arg(long, default_value = "knuckle.fmu")]
    pub out: std::path::PathBuf,
    /// The FMU library (default: libknuckle_fmu.so beside this executable, from
    /// `cargo build --release -p knuckle-fmu`).
    #[arg(long)]
    pub library: Option<std::path::PathBuf>,
}

/// `knuckle fmu`: writes the FMI 2.0 co-simulation archive.
pub fn fmu_command(args: &FmuArgs) -> Result<String, CliError> {
    let spec = crane().info;
    let configuration =
        Configuration::from_name(&args.config).ok_or_else(|| unknown_configuration(spec, &args.config))?;
    // The archive's path is checked before the library is read and zipped.
    crate::io::atomic::check_target(&args.out).map_err(|e| CliError::Fmu(e.into()))?;
    let library = args.library.clone().unwrap_or_else(crate::fmi::archive::default_library);
    let size = crate::fmi::archive::write_fmu(configuration, &library, &args.out)?;
    let variables = crate::fmi::variables::variables();
    let count = |c: crate::fmi::variables::Causality| variables.iter().filter(|v| v.causality == c).count();
    use crate::fmi::variables::Causality::*;
    Ok(format!(
        "wrote {} ({:.1} MB): FMI 2.0 co-simulation, model identifier `{}`, GUID {}, parameters at `{}`; {} parameters, \
         {} inputs, {} outputs\n",
        args.out.display(),
        size as f64 / 1e6,
        crate::fmi::MODEL_IDENTIFIER,
        crate::fmi::guid(configuration),
        configuration.name(),
        count(Parameter),
        count(Input),
        count(Output)
    ))
}
