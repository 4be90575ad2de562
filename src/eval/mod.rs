//! Evaluation at scale (`fruitcount eval`): the paper's mission scheduler, strategies,
//! parallel runs appending one JSON line per mission, resuming, and the paper's tables.
//!
//! # How it works
//!
//! 1. **Scheduler** (`schedule`, [`schedule()`]): mission `i` of seed `S` draws, from a
//!    ChaCha8 stream seeded by `S` and numbered `i`, a species (uniform over the three), a
//!    number of beds (uniform 1..=27), that many distinct beds (a partial Fisher–Yates
//!    shuffle, then sorted) and the seed of a random plant configuration. It is a pure
//!    function of `(S, i)`.
//! 2. **Strategies** (`schedule`, [`Strategy`]): `default`, the project's (viewpoints passed
//!    as fast as the camera's exposure allows, nearly level, no stop), and `paper`, Szolc et
//!    al.'s in this simulator (the same viewpoints, 3 m from the plant plane and 0.7 m above
//!    the plant centre, stopping and hovering at each, a TSP tour, aisle changes around the
//!    shelf ends).
//! 3. **Run** (`run`): missions fly in parallel on the rayon pool; each finished one is
//!    handed over as its record line.
//! 4. **Results file** (`results`, [`ResultsFile`]): one JSON object per line: the mission
//!    report of `fruitcount mission --json` plus `index`, `seed` and `strategy`. Lines are
//!    appended and flushed as missions finish, in completion order, so a killed run keeps
//!    every finished mission and a rerun with the same file skips them.
//! 5. **Summary** (`summary`, [`Summary`]): Table 1 (the mean of each score term) and Table 2
//!    (missions with missing beds, collisions, counting errors, voided).

mod results;
mod run;
mod schedule;
mod summary;

pub use results::{
    BedOutcome, EvalSpec, Outcome, OutcomeLine, ResultsFile, append_line, check_records,
    read_lines, read_records, settings_of_line,
};
pub use run::{BagSelection, fly_and_record, fly_scheduled, parse_indices, run, run_recorded};
pub use schedule::{
    DISTANCE_WEIGHT_S_PER_M, PAPER_DWELL_S, STEADY_M, STEADY_S, Scheduled, Strategy, schedule,
};
pub use summary::{Comparison, Share, Summary, comparison_text};
