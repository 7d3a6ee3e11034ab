//! The `pidtune` binary end to end: arguments, JSON, files, exit codes.
//! One module per command or concern beside this file; `util.rs` holds the
//! helpers they share.

mod adversarial;
mod audit;
mod commission;
mod compare;
mod data_loss;
mod defaults;
mod identify;
mod inputs;
mod loops;
mod map;
mod model_set;
mod real_logs;
mod relay;
mod reproduce;
mod rules;
mod simulate;
mod stand_in;
mod suite;
mod table;
mod tradeoff;
mod tune;
mod util;

use util::{
    EXAMPLE_LOOPS, arg, assert_refused, example, identify_heater, is_png, json, pidtune, short_tune,
};
