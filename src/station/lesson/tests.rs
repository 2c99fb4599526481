//! Lesson plans read and run against the UTNRS's readings and failures.

use super::*;
use crate::cycle::Command;

fn utnrs() -> RigInfo {
    crate::station::utnrs_cab().1
}

const PLAN: &str = r#"
[lesson]
name = "Trim pump failure on the dive"
vehicle_kind = "utnrs"

[[step]]
at_s = 2
message = "brief the trainee"

[[step]]
at_s = 4
fail = "trim_pump"

[[step]]
when = { reading = "instrument.depth", above = 30 }
command = { command = "set_current", speed_m_s = 0.5, towards_deg = 90 }
message = "a current sets in"
"#;

fn errors(text: &str) -> String {
    parse("plan.toml", text, &utnrs()).unwrap_err().to_string()
}

#[test]
fn a_plan_is_read_into_its_steps_in_words() {
    let plan = parse("plan.toml", PLAN, &utnrs()).unwrap();
    assert_eq!(plan.name, "Trim pump failure on the dive");
    let texts: Vec<&str> = plan.steps.iter().map(|s| s.text.as_str()).collect();
    assert_eq!(
        texts,
        [
            "at 2 s: brief the trainee",
            "at 4 s: fail trim pump",
            "when instrument.depth > 30: current 0.5 m/s towards 90°: a current sets in"
        ]
    );
    assert_eq!(plan.steps[1].command, Some(Command::SetFailure { index: 3 }));
    let depth = crate::sim::Instruments::QUANTITIES.iter().position(|q| q.spec().name == "instrument.depth");
    assert!(
        matches!(plan.steps[2].when, Trigger::Reading { index, above: true, .. } if Some(index) == depth)
    );
}

#[test]
fn steps_come_in_order_each_once_at_its_time_or_its_reading() {
    let plan = parse("plan.toml", PLAN, &utnrs()).unwrap();
    let depth = match plan.steps[2].when {
        Trigger::Reading { index, .. } => index,
        Trigger::At(_) => unreachable!("the third step is triggered"),
    };
    let mut readings = vec![0.0; crate::sim::Instruments::QUANTITIES.len()];
    readings[depth] = 50.0;
    let mut run = LessonRun::start(plan, "plan.toml".into(), 1000, 10.0);
    assert!(run.due(11.9, &readings).is_none(), "not before 2 s");
    let (first, _) = run.due(12.0, &readings).unwrap();
    run.came(first, 12.0);
    assert!(run.due(12.0, &readings).is_none(), "the deep reading waits for the step before it");
    let (second, step) = run.due(14.05, &readings).unwrap();
    assert_eq!((second, step.command), (1, Some(Command::SetFailure { index: 3 })));
    run.came(second, 14.05);
    readings[depth] = 20.0;
    assert!(run.due(20.0, &readings).is_none(), "20 ft is not above 30");
    readings[depth] = 30.5;
    let (third, _) = run.due(21.0, &readings).unwrap();
    run.came(third, 21.0);
    assert!(run.finished() && run.due(30.0, &readings).is_none());
    let view = run.view(25.0);
    assert_eq!((view.started_tick, view.elapsed_s, view.next), (1000, 15.0, None));
    let came: Vec<Option<f64>> = view.steps.iter().map(|s| s.came_s).collect();
    assert_eq!(came, [Some(2.0), Some(4.050000000000001), Some(11.0)]);
}

#[test]
fn a_bad_plan_names_each_error_by_its_step_key_and_value() {
    let text = PLAN
        .replace("at_s = 4", "at_s = -1")
        .replace("trim_pump", "bilge_pump")
        .replace("above = 30", "above = nan");
    let found = errors(&text);
    assert!(found.contains("step[2].at_s = -1: must be a number of seconds, 0 or more"), "{found}");
    assert!(found.contains("step[2].fail = \"bilge_pump\": the vehicle has no such failure"), "{found}");
    assert!(found.contains("main_thruster, athwartship_thruster, aux_thrusters, trim_pump"), "{found}");
    assert!(found.contains("step[3].when.above = nan: must be a finite number"), "{found}");
    assert!(found.contains("plan.toml:"), "{found}");
}

#[test]
fn a_plan_never_arms_and_is_refused_on_another_vehicle_or_with_a_step_that_does_nothing() {
    let arms = PLAN.replace(r#"fail = "trim_pump""#, r#"command = { command = "arm" }"#);
    assert!(errors(&arms).contains("a lesson plan never arms"), "{}", errors(&arms));
    let other = PLAN.replace(r#"vehicle_kind = "utnrs""#, r#"vehicle_kind = "sub300""#);
    assert!(errors(&other).contains("the plan is for a sub300"), "{}", errors(&other));
    let idle = PLAN.replace(r#"fail = "trim_pump""#, "");
    assert!(
        errors(&idle).contains("step[2]") && errors(&idle).contains("the step does nothing"),
        "{}",
        errors(&idle)
    );
    let both = PLAN.replace("at_s = 2\n", "at_s = 2\nwhen = { reading = \"instrument.depth\", below = 3 }\n");
    assert!(errors(&both).contains("exactly one of at_s and when"), "{}", errors(&both));
    let unknown = PLAN.replace("at_s = 2\n", "at_s = 2\nafter_s = 3\n");
    assert!(errors(&unknown).contains("unknown field `after_s`"), "{}", errors(&unknown));
    let far = PLAN.replace("speed_m_s = 0.5", "speed_m_s = 99");
    assert!(errors(&far).contains("current speed m/s 99 is outside 0..=10"), "{}", errors(&far));
    assert!(errors("[lesson]\nname = \"x\"\n").contains("the plan has no [[step]]"));
    let nowhere = PLAN.replace("instrument.depth", "instrument.altitude");
    assert!(errors(&nowhere).contains("the vehicle has no such reading"), "{}", errors(&nowhere));
}

#[test]
fn every_shipped_lesson_plan_reads_for_its_vehicle() {
    let sub300 = RigInfo {
        vehicle_kind: "sub300",
        quantities: &crate::rov::console::QUANTITIES,
        failures: &crate::rov::console::THRUSTER_FAILURES[..5],
        ..utnrs()
    };
    let plans: Vec<_> =
        crate::shipped::FILES.iter().filter(|f| f.path.starts_with("hw-profiles/lessons/")).collect();
    assert_eq!(plans.len(), 3);
    for file in plans {
        let info = if file.path.contains("sub300") { &sub300 } else { &utnrs() };
        let plan = parse(file.path, file.text, info).unwrap_or_else(|e| panic!("{e}"));
        assert!(plan.steps.len() >= 5 && !plan.description.is_empty(), "{}", file.path);
    }
}

#[test]
fn a_step_with_two_actions_is_refused_at_its_own_line() {
    let two = PLAN.replace(r#"fail = "trim_pump""#, "fail = \"trim_pump\"\nclear = \"trim_pump\"");
    let found = errors(&two);
    assert!(found.contains("step[2]: a step gives at most one of command, fail and clear"), "{found}");
    assert!(!found.contains("plan.toml:1:"), "named at the step, not the file's first line: {found}");
}
