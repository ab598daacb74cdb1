//! The study's shared growth changes no figure: every run equals the two separate runs
//! (Section 4, Section 5) that the paper describes, grown from the same seed, and every
//! pairwise figure equals `compare` of the maps.

use roadmap_monitor::catalogue::load_scene;
use roadmap_monitor::compare::compare;
use roadmap_monitor::sampling::{Connect, Method, Prm, SamplerSettings, sample_nodes};
use roadmap_monitor::study::{StudyConfig, StudyError, run_study};
use roadmap_monitor::{Criterion, Monitor, MonitorConfig, UsableBasis};

fn config(space: &dyn roadmap_monitor::space::StateSpace) -> StudyConfig {
    let settings = SamplerSettings {
        bounds_as_walls: true,
        ..SamplerSettings::default()
    };
    let mut mixed = Vec::new();
    for (i, &m) in Method::ALL.iter().enumerate() {
        mixed.extend(sample_nodes(space, m, &settings, 8, 100 + i as u64).unwrap());
    }
    StudyConfig {
        runs: 2,
        first_seed: 3,
        steps: 4,
        step_sizes: Default::default(),
        table2_nodes: 25,
        max_nodes: 400,
        table3_pair_runs: 1,
        connect: Connect::All,
        settings: settings.clone(),
        usable_fraction: 0.01,
        usable_basis: UsableBasis::Largest,
        confidence: 0.95,
        criterion: Criterion::default(),
        uniform_witnesses: sample_nodes(space, Method::Basic, &settings, 30, 9).unwrap(),
        mixed_witnesses: mixed,
    }
}

fn monitor<'a>(
    space: &'a dyn roadmap_monitor::space::StateSpace,
    witnesses: &[Vec<f64>],
    criterion: Criterion,
) -> Monitor<&'a dyn roadmap_monitor::space::StateSpace> {
    let config = MonitorConfig::builder(space.state_dimension())
        .witnesses(witnesses.to_vec())
        .criterion(criterion)
        .build()
        .unwrap();
    Monitor::new(config, space).unwrap()
}

#[test]
fn shared_growth_equals_separate_runs() {
    let scene = load_scene("boxes-2d").unwrap();
    let space = &*scene.space;
    let config = config(space);
    let study = run_study(space, &config, &|| {}).unwrap();
    assert_eq!(study.runs.len(), 10);
    for run in &study.runs {
        let step = config.step_of(run.method);
        // Section 4 alone: `steps` steps, then on to the stop or the cap.
        let mut m4 = monitor(space, &config.uniform_witnesses, config.criterion.clone());
        let mut prm = Prm::new(
            space,
            run.method,
            &config.settings,
            run.seed,
            config.connect,
        )
        .unwrap();
        let mut stop = None;
        let mut points = Vec::new();
        for i in 1.. {
            let record = prm.step(step, &mut m4).unwrap();
            if i <= config.steps {
                points.push((
                    record.report.figures.witness_queries,
                    record.report.trapped,
                    record.report.revealing,
                ));
            }
            if stop.is_none() && record.report.converged {
                stop = Some(i);
            }
            if i >= config.steps && (stop.is_some() || prm.nodes() + step > config.max_nodes) {
                break;
            }
        }
        let shared: Vec<_> = run
            .section4
            .iter()
            .map(|p| (p.witness_queries, p.trapped, p.revealing))
            .collect();
        assert_eq!(shared, points, "{} seed {}", run.method, run.seed);
        assert_eq!(run.section4_stop, stop, "{} seed {}", run.method, run.seed);

        // Section 5 alone: Table 2 at 25 nodes, then steps to the stop or the cap.
        let mut m5 = monitor(
            space,
            &config.mixed_witnesses,
            config.criterion.clone() | Criterion::node_cap(config.max_nodes),
        );
        let mut prm = Prm::new(
            space,
            run.method,
            &config.settings,
            run.seed,
            config.connect,
        )
        .unwrap();
        let first = prm.step(config.table2_nodes, &mut m5).unwrap();
        assert_eq!(
            run.table2.witness_queries,
            first.report.figures.witness_queries
        );
        assert_eq!(run.table2.components, first.report.figures.components);
        assert_eq!(run.table2.validity_checks, first.sampler.validity_checks);
        assert_eq!(run.table2_map, prm.roadmap());
        let mut last = first;
        while !m5.should_stop() && prm.nodes() < config.max_nodes {
            last = prm
                .step(step.min(config.max_nodes - prm.nodes()), &mut m5)
                .unwrap();
        }
        assert_eq!(run.table3.nodes, last.report.figures.nodes);
        assert_eq!(
            run.table3.witness_queries,
            last.report.figures.witness_queries
        );
        assert_eq!(
            run.table3.usable_components,
            last.report.figures.usable_components
        );
        assert_eq!(run.table3.converged, last.report.converged);
        assert_eq!(run.table3_map, prm.roadmap());
    }
    for pair in &study.pairs {
        let of = |m: Method| {
            study
                .runs
                .iter()
                .find(|r| r.method == m && r.seed == pair.seed)
                .unwrap()
        };
        let c = compare(
            &space,
            &of(pair.a).table2_map,
            &of(pair.b).table2_map,
            &[],
            0.01,
            UsableBasis::Largest,
        )
        .unwrap();
        assert_eq!(
            (
                pair.table2.revealing_a_to_b,
                pair.table2.trapped_b_to_a,
                pair.table2.spanning_a_to_b
            ),
            (c.a_to_b.revealing, c.b_to_a.trapped, c.a_to_b.spanning)
        );
        assert_eq!(pair.table3.is_some(), pair.seed == config.first_seed);
    }
}

#[test]
fn zero_counts_are_refused() {
    let scene = load_scene("boxes-2d").unwrap();
    let space = &*scene.space;
    let mut bad = config(space);
    bad.runs = 0;
    assert!(matches!(
        run_study(space, &bad, &|| {}),
        Err(StudyError::Zero { what: "runs" })
    ));
    let mut bad = config(space);
    bad.step_sizes.insert(Method::Gauss, 0);
    assert!(matches!(
        run_study(space, &bad, &|| {}),
        Err(StudyError::ZeroStep {
            method: Method::Gauss
        })
    ));
    let mut bad = config(space);
    bad.uniform_witnesses[0] = vec![f64::NAN, 0.5];
    assert!(matches!(
        run_study(space, &bad, &|| {}),
        Err(StudyError::Monitor(_))
    ));
}
