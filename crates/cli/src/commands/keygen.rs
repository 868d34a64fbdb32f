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
    // An existing file is the user's mistake (exit 2); a full disk is a failure (exit 1).
    files::write_key_file(&args.out, &keypair).map_err(CliError::node)?;
    println!("{}", keypair.public());
    Ok(())
}
