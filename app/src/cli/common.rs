//! Arguments and helpers shared by the subcommands.
