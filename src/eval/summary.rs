//! The paper's tables (Table 1: the mean of each score term; Table 2: missions with missing
//! beds, collisions, counting errors, voided), and one results file against another.

use super::results::Outcome;
use crate::score::Points;
use crate::{Error, Result};
use serde::Serialize;

/// A count and its share of the missions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Share {
    /// How many missions.
    pub missions: usize,
    /// Their share, 0..1.
    pub share: f64,
}

/// The paper's Tables 1 and 2 over a set of missions.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Missions summarised.
    pub missions: usize,
    /// Table 1: the mean of each term (p_f, p_t, p_d, p_c) and of the total.
    pub mean: Points,
    /// Table 2: missions where some bed was not seen from both sides.
    pub missing_beds: Share,
    /// Missions with at least one collision.
    pub with_collisions: Share,
    /// Missions whose count is not the truth.
    pub counting_errors: Share,
    /// Void missions.
    pub voided: Share,
    /// Table 2: missions with a fault injected or noticed.
    pub with_faults: Share,
    /// Table 2: of those, missions that ended complete and not void.
    pub recovered: Share,
    /// Table 2: missions whose count says it is incomplete.
    pub incomplete: Share,
    /// Mean mission time, s.
    pub mean_time_s: f64,
    /// Mean distance flown, m.
    pub mean_distance_m: f64,
    /// Mean number of beds.
    pub mean_beds: f64,
    /// The bounds' means over the missions that carry them (records written before the
    /// bounds do not).
    pub bound: Option<BoundSummary>,
}

/// The means of the missions' bounds ([`crate::bound`]) beside the achieved ones.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BoundSummary {
    /// Missions with a bound.
    pub missions: usize,
    /// Mean achieved total over those missions.
    pub achieved: f64,
    /// Mean best score through the plans' views.
    pub views_best: f64,
    /// Mean time bound through the views, s.
    pub views_time_s: f64,
    /// Mean distance bound through the views, m.
    pub views_distance_m: f64,
    /// Mean best score from anywhere a frame counts.
    pub anywhere_best: f64,
    /// Mean achieved time, s, and distance, m, over those missions.
    pub achieved_time_s: f64,
    /// Mean achieved distance, m.
    pub achieved_distance_m: f64,
}

impl BoundSummary {
    fn of(records: &[Outcome]) -> Option<Self> {
        let with: Vec<(&Outcome, crate::bound::MissionBound)> = records
            .iter()
            .filter_map(|r| r.bound.map(|b| (r, b)))
            .collect();
        let n = with.len();
        if n == 0 {
            return None;
        }
        let mean = |f: &dyn Fn(&(&Outcome, crate::bound::MissionBound)) -> f64| {
            with.iter().map(f).sum::<f64>() / n as f64
        };
        Some(Self {
            missions: n,
            achieved: mean(&|(r, _)| r.points.total),
            views_best: mean(&|(_, b)| b.views.best),
            views_time_s: mean(&|(_, b)| b.views.time_s),
            views_distance_m: mean(&|(_, b)| b.views.distance_m),
            anywhere_best: mean(&|(_, b)| b.anywhere.best),
            achieved_time_s: mean(&|(r, _)| r.time_s),
            achieved_distance_m: mean(&|(r, _)| r.distance_m),
        })
    }

    fn text(&self) -> String {
        format!(
            "best possible (mean of {} missions): {:.2} through the plans' views (≥ {:.1} s, ≥ {:.1} m; achieved {:.2} = {:.0} % of it in {:.1} s, {:.1} m), {:.2} from anywhere a frame counts\n",
            self.missions,
            self.views_best,
            self.views_time_s,
            self.views_distance_m,
            self.achieved,
            100.0 * self.achieved / self.views_best,
            self.achieved_time_s,
            self.achieved_distance_m,
            self.anywhere_best
        )
    }
}

impl Summary {
    /// The summary of `records` (in any order).
    ///
    /// # Errors
    /// [`Error::Usage`] for no records.
    pub fn of(records: &[Outcome]) -> Result<Self> {
        let n = records.len();
        if n == 0 {
            return Err(Error::Usage("no missions to summarise".into()));
        }
        let mean = |f: &dyn Fn(&Outcome) -> f64| records.iter().map(f).sum::<f64>() / n as f64;
        let share = |f: &dyn Fn(&Outcome) -> bool| {
            let k = records.iter().filter(|r| f(r)).count();
            Share {
                missions: k,
                share: k as f64 / n as f64,
            }
        };
        Ok(Self {
            missions: n,
            mean: Points {
                fruit: mean(&|r| r.points.fruit),
                time: mean(&|r| r.points.time),
                distance: mean(&|r| r.points.distance),
                collision: mean(&|r| r.points.collision),
                total: mean(&|r| r.points.total),
            },
            missing_beds: share(&|r| r.missing_beds()),
            with_collisions: share(&|r| r.collisions > 0),
            counting_errors: share(&|r| r.count != r.truth),
            voided: share(&|r| r.void.is_some()),
            with_faults: share(&|r| r.faults.is_some()),
            recovered: share(&|r| r.faults.is_some() && r.complete && r.void.is_none()),
            incomplete: share(&|r| !r.complete),
            mean_time_s: mean(&|r| r.time_s),
            mean_distance_m: mean(&|r| r.distance_m),
            mean_beds: mean(&|r| r.beds.len() as f64),
            bound: BoundSummary::of(records),
        })
    }

    /// The two tables as text.
    pub fn text(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let m = &self.mean;
        let _ = writeln!(s, "Table 1: mean score over {} missions", self.missions);
        let _ = writeln!(s, "  p_f (fruit)      {:8.2}", m.fruit);
        let _ = writeln!(s, "  p_t (time)       {:8.2}", m.time);
        let _ = writeln!(s, "  p_d (distance)   {:8.2}", m.distance);
        let _ = writeln!(s, "  p_c (collisions) {:8.2}", m.collision);
        let _ = writeln!(s, "  p   (total)      {:8.2}", m.total);
        let _ = writeln!(s, "Table 2: missions with problems");
        for (name, x) in [
            ("missing beds", self.missing_beds),
            ("collisions", self.with_collisions),
            ("counting errors", self.counting_errors),
            ("voided", self.voided),
            ("with faults", self.with_faults),
            ("recovered", self.recovered),
            ("incomplete", self.incomplete),
        ] {
            let _ = writeln!(
                s,
                "  {name:<16} {:5}  {:6.2} %",
                x.missions,
                100.0 * x.share
            );
        }
        let _ = writeln!(
            s,
            "mean mission: {:.1} beds, {:.1} s, {:.1} m",
            self.mean_beds, self.mean_time_s, self.mean_distance_m
        );
        if let Some(b) = &self.bound {
            s.push_str(&b.text());
        }
        s
    }
}

/// How one results file fares against another on the missions they share (the same
/// evaluation seed and index: the same mission and world).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Comparison {
    /// Missions in both files.
    pub common: usize,
    /// Missions where the first scores more.
    pub wins: usize,
    /// Missions where both score the same.
    pub ties: usize,
    /// Missions where the second scores more.
    pub losses: usize,
    /// The mean of the first's totals over the second's, on the common missions.
    pub ratio_of_means: f64,
    /// The median of the per-mission ratios of totals (missions where the second scored > 0).
    pub median_ratio: Option<f64>,
}

impl Comparison {
    /// `a` against `b`.
    pub fn of(a: &[Outcome], b: &[Outcome]) -> Self {
        let key = |r: &Outcome| (r.eval_seed, r.index);
        let totals_b: std::collections::HashMap<(u64, u64), f64> =
            b.iter().map(|s| (key(s), s.points.total)).collect();
        let pairs: Vec<(f64, f64)> = a
            .iter()
            .filter_map(|r| totals_b.get(&key(r)).map(|&t| (r.points.total, t)))
            .collect();
        let wins = pairs.iter().filter(|p| p.0 > p.1).count();
        let ties = pairs.iter().filter(|p| p.0 == p.1).count();
        let (sa, sb) = pairs
            .iter()
            .fold((0.0, 0.0), |(x, y), p| (x + p.0, y + p.1));
        let mut ratios: Vec<f64> = pairs
            .iter()
            .filter(|p| p.1 > 0.0)
            .map(|p| p.0 / p.1)
            .collect();
        ratios.sort_by(f64::total_cmp);
        let median_ratio = (!ratios.is_empty()).then(|| {
            let m = ratios.len() / 2;
            if ratios.len() % 2 == 1 {
                ratios[m]
            } else {
                (ratios[m - 1] + ratios[m]) / 2.0
            }
        });
        Self {
            common: pairs.len(),
            wins,
            ties,
            losses: pairs.len() - wins - ties,
            ratio_of_means: if sb != 0.0 { sa / sb } else { f64::NAN },
            median_ratio,
        }
    }
}

/// Tables 1 and 2 side by side, one column per results file, then each file against the first.
pub fn comparison_text(
    names: &[String],
    summaries: &[Summary],
    against_first: &[Comparison],
) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let w = names.iter().map(|n| n.len()).max().unwrap_or(0).max(10);
    let row = |s: &mut String, label: &str, cells: Vec<String>| {
        let _ = write!(s, "  {label:<18}");
        for c in cells {
            let _ = write!(s, " {c:>w$}");
        }
        s.push('\n');
    };
    let _ = writeln!(s, "Table 1: mean score");
    row(&mut s, "", names.to_vec());
    row(
        &mut s,
        "missions",
        summaries.iter().map(|x| x.missions.to_string()).collect(),
    );
    type Mean = fn(&Summary) -> f64;
    let means: [(&str, Mean); 5] = [
        ("p_f (fruit)", |x| x.mean.fruit),
        ("p_t (time)", |x| x.mean.time),
        ("p_d (distance)", |x| x.mean.distance),
        ("p_c (collisions)", |x| x.mean.collision),
        ("p   (total)", |x| x.mean.total),
    ];
    for (label, f) in means {
        row(
            &mut s,
            label,
            summaries.iter().map(|x| format!("{:.2}", f(x))).collect(),
        );
    }
    let _ = writeln!(s, "Table 2: missions with problems");
    type Count = fn(&Summary) -> Share;
    let counts: [(&str, Count); 7] = [
        ("missing beds", |x| x.missing_beds),
        ("collisions", |x| x.with_collisions),
        ("counting errors", |x| x.counting_errors),
        ("voided", |x| x.voided),
        ("with faults", |x| x.with_faults),
        ("recovered", |x| x.recovered),
        ("incomplete", |x| x.incomplete),
    ];
    for (label, f) in counts {
        row(
            &mut s,
            label,
            summaries
                .iter()
                .map(|x| format!("{} ({:.1} %)", f(x).missions, 100.0 * f(x).share))
                .collect(),
        );
    }
    row(
        &mut s,
        "mean time, s",
        summaries
            .iter()
            .map(|x| format!("{:.1}", x.mean_time_s))
            .collect(),
    );
    row(
        &mut s,
        "mean distance, m",
        summaries
            .iter()
            .map(|x| format!("{:.1}", x.mean_distance_m))
            .collect(),
    );
    if summaries.iter().any(|x| x.bound.is_some()) {
        row(
            &mut s,
            "best through views",
            summaries
                .iter()
                .map(|x| {
                    x.bound.map_or("n/a".into(), |b| {
                        format!(
                            "{:.2} ({:.0} %)",
                            b.views_best,
                            100.0 * b.achieved / b.views_best
                        )
                    })
                })
                .collect(),
        );
    }
    for (name, c) in names.iter().skip(1).zip(against_first) {
        let median = c
            .median_ratio
            .map_or("n/a".to_string(), |m| format!("{m:.3}"));
        let _ = writeln!(
            s,
            "{} against {name}: {} common missions, better on {}, equal on {}, worse on {}; ratio of means {:.3}, median ratio {median}",
            names[0], c.common, c.wins, c.ties, c.losses, c.ratio_of_means
        );
    }
    s
}
