//! `teleglove fingers`: the paper's finger retargeting by hand.

/// Arguments of `teleglove fingers`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Fingertip polar angles φ in degrees, thumb first: five comma-separated numbers.
    #[arg(long, value_delimiter = ',', num_args = 5)]
    pub phi_deg: Vec<f64>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    anyhow::bail!("finger retargeting is being built (issue 2); got φ = {:?}°", args.phi_deg)
}
