//! `navchain keygen`: writes a new ed25519 key file for a robot (mode 0600) and prints its public
//! key. The seed comes from the operating system's random source.

use std::path::PathBuf;

use navchain_node::files;

use crate::CliError;

#[derive(clap::Args)]
pub struct KeygenArgs {
    /// Where to write the key file; it must not exist yet.
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(args: KeygenArgs) -> Result<(), CliError> {
    let keypair = files::generate_keypair();
    files::write_key_file(&args.out, &keypair).map_err(CliError::input)?;
    println!("{}", keypair.public());
    Ok(())
}
