//! How a command fails, classified by exit code.

/// A failure of a `hil` command.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad input: one line naming the argument, file or field; exit code 2.
    #[error("{0}")]
    Usage(String),
    /// The command ran and failed; exit code 1.
    #[error(transparent)]
    Failed(#[from] anyhow::Error),
}

impl CliError {
    /// A usage error.
    pub fn usage(msg: impl Into<String>) -> Self {
        CliError::Usage(msg.into())
    }

    /// A failure with a message.
    pub fn failed(msg: impl std::fmt::Display) -> Self {
        CliError::Failed(anyhow::anyhow!("{msg}"))
    }

    /// A failure that is an error with sources (an [`ipc::IpcError`] and iceoryx2's
    /// own): printed as its chain.
    pub fn error(e: impl std::error::Error + Send + Sync + 'static) -> Self {
        CliError::Failed(anyhow::Error::new(e))
    }

    /// The same failure under `what` was being done (`what: ` before its chain).
    pub fn context(self, what: &'static str) -> Self {
        match self {
            CliError::Usage(m) => CliError::Usage(format!("{what}: {m}")),
            CliError::Failed(e) => CliError::Failed(e.context(what)),
        }
    }

    /// Its exit code: 2 for bad input, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Usage(_) => 2,
            CliError::Failed(_) => 1,
        }
    }
}
