//! `ribbon completions SHELL`: print a completion script for the shell,
//! generated from the same clap definitions as `--help`, so it never lags
//! behind the flags.

use std::io::Write;

use clap::CommandFactory;
use clap_complete::Shell;

/// Arguments of `ribbon completions`.
#[derive(Debug, Clone, clap::Args)]
#[command(after_help = "Install, e.g.:
  ribbon completions bash > ~/.local/share/bash-completion/completions/ribbon
  ribbon completions zsh > ~/.zfunc/_ribbon        # with fpath+=~/.zfunc before compinit
  ribbon completions fish > ~/.config/fish/completions/ribbon.fish")]
pub struct CompletionsArgs {
    /// The shell to complete for.
    #[arg(value_enum, value_name = "SHELL")]
    pub shell: Shell,
}

/// The completion script of `ribbon` for `shell`.
pub fn script(shell: Shell) -> Vec<u8> {
    let mut cmd = super::Cli::command();
    let mut out = Vec::new();
    clap_complete::generate(shell, &mut cmd, "ribbon", &mut out);
    out
}

/// Run `ribbon completions`. A closed pipe (`| head`) ends it quietly.
pub fn run(args: &CompletionsArgs) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    match out
        .write_all(&script(args.shell))
        .and_then(|()| out.flush())
    {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}
