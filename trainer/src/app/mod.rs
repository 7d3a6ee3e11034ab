//! The application layer between the CLI and the libraries: each command's
//! work from a resolved loop to its outputs. The CLI only parses flags and
//! prints what these return; the experiments call them too.

pub mod run_dir;

pub mod active;
pub mod commission;
pub mod compare;
pub mod identify;
pub mod launch;
pub mod map;
pub mod pretrain;
pub mod relay;
pub mod simulate;
pub mod suite;
pub mod switch_rule_audit;
pub mod table;
pub mod tradeoff;
pub mod tune;
pub mod tuning_rules;

pub use run_dir::RunDir;
pub use run_dir::new_run_dir;
