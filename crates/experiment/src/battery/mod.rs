//! The benchmark battery: named, versioned sets of conditions (`spec`), every contender flown on
//! every flight of one (`run`), and the verdicts drawn from the rows (`verdict`). The training
//! battery is what `examples/tuned/` tunes on; the test battery is what every verdict is judged on.

pub mod run;
pub mod spec;
pub mod verdict;

pub use run::{fly, FlightRow};
pub use spec::{Battery, Condition, AXES};
pub use verdict::{verdict, Standing, Verdict, WEIGHTINGS};
