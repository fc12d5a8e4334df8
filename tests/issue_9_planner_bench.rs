//! Issue 9 (planner test bench on generated houses): the bench's results are the same for a seed
//! whatever the thread count (timings aside), a planner's bad path is a clear error naming the
//! planner, and "no path" ends a run as such.

use gvln_env::planner::{
    BenchConfig, BuiltinPlanner, CaseInfo, PlanRequest, Planner, PlannerBench, PlannerFactory, RunOutcome,
};

fn small() -> BenchConfig {
    BenchConfig {
        houses: 1,
        pairs: 3,
        seed: 7,
        max_steps: 150,
        ..Default::default()
    }
}

/// The report JSON without its wall-clock parts.
fn strip(mut v: serde_json::Value) -> serde_json::Value {
    v.as_object_mut().unwrap().remove("seconds");
    for p in v["planners"].as_array_mut().unwrap() {
        p.as_object_mut().unwrap().remove("timing");
    }
    v
}

#[test]
fn results_are_deterministic_for_a_seed_across_thread_counts() {
    let bench = PlannerBench::new(small()).unwrap();
    let planners = [BuiltinPlanner::Astar, BuiltinPlanner::DstarLite];
    let f: Vec<&dyn PlannerFactory> = planners.iter().map(|p| p as &dyn PlannerFactory).collect();
    let run = |n: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
            .install(|| bench.run(&f, None))
            .unwrap()
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.runs.len(), 3 * 2);
    assert_eq!(strip(a.to_json()), strip(b.to_json()));
    for (x, y) in a.runs.iter().zip(&b.runs) {
        assert_eq!(x.trajectory_m, y.trajectory_m, "bit-identical trajectories");
        assert!(x.steps > 0 && x.plan_calls >= 1, "{x:?}");
        assert_eq!(x.trajectory_m.len(), x.steps + 1);
    }
    // another seed draws other pairs
    let other = PlannerBench::new(BenchConfig { seed: 8, ..small() })
        .unwrap()
        .house(0)
        .unwrap();
    assert_ne!(other.cases, a.cases);
}

struct Bad(&'static str);
struct BadPlanner(&'static str);

impl PlannerFactory for Bad {
    fn name(&self) -> String {
        format!("bad_{}", self.0)
    }
    fn make(&self, _case: &CaseInfo) -> gvln_env::Result<Box<dyn Planner>> {
        Ok(Box::new(BadPlanner(self.0)))
    }
}

impl Planner for BadPlanner {
    fn plan(&mut self, req: &PlanRequest<'_>) -> gvln_env::Result<Option<Vec<[f32; 2]>>> {
        let s = req.start_m();
        Ok(match self.0 {
            "nan" => Some(vec![s, [f32::NAN, s[1]]]),
            "far" => Some(vec![s, [s[0] + 1.0e4, s[1]]]),
            "empty" => Some(vec![]),
            _ => None,
        })
    }
}

#[test]
fn bad_paths_are_clear_errors_and_no_path_ends_the_run() {
    let bench = PlannerBench::new(BenchConfig { pairs: 1, ..small() }).unwrap();
    for (kind, words) in [
        ("nan", "non-finite"),
        ("far", "outside the map"),
        ("empty", "empty path"),
    ] {
        let e = bench.run(&[&Bad(kind)], None).unwrap_err().to_string();
        assert!(e.contains(words) && e.contains(&format!("bad_{kind}")), "{kind}: {e}");
    }
    let r = bench.run(&[&Bad("none")], None).unwrap();
    assert_eq!(r.runs[0].outcome, RunOutcome::NoPath);
    assert_eq!((r.runs[0].steps, r.runs[0].plan_calls), (0, 1));
    assert_eq!(r.planners[0].failures.get("no_path"), Some(&1));
    // duplicate names and an empty planner list are refused
    assert!(bench.run(&[], None).is_err());
    let e = bench
        .run(&[&BuiltinPlanner::Astar, &BuiltinPlanner::Astar], None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("twice"), "{e}");
    assert!(BuiltinPlanner::parse("rrt")
        .unwrap_err()
        .to_string()
        .contains("theta_star"));
}
