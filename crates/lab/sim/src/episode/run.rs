//! One episode end to end: the controller node a run uses (from its scenario) and `run_episode`, the world and the node stepped at 10 Hz until the run ends.

use super::*;

/// The controller node a run uses: the scenario's node setup
/// ([`Scenario::node_setup`]: its map and goal, the condition's robot role and what it
/// merges) with the node's settings of [`EpisodeOptions::node_config`]. `pia control`
/// builds its node from the same setup, through `pia-control` alone.
///
/// # Errors
/// [`SimError::Scenario`] for a map that does not build; [`SimError::Params`] or
/// [`SimError::Setup`] for parameters or settings that do not validate.
pub fn controller_node(scn: &Scenario, condition: &RunCondition, opts: &EpisodeOptions) -> Result<ControlNode, SimError> {
    Ok(scn.node_setup(condition, &opts.params, &opts.node_config())?.build()?)
}

/// Runs one episode, handing every message to `sink` in time order.
pub fn run_episode(
    scn: &Scenario,
    volunteer: &Volunteer,
    condition: &RunCondition,
    id: &RunId,
    opts: &EpisodeOptions,
    mut predictor: Option<&mut dyn PredictorHook>,
    sink: &mut dyn FnMut(u64, RunMessage),
) -> Result<EpisodeResult, SimError> {
    let mut world = World::new(scn, volunteer, condition, id, opts)?;
    let mut node = controller_node(scn, condition, opts)?;
    let goal = world.goal();
    for m in world.preamble() {
        sink(0, m);
    }
    let mut last_diag: Option<Diagnostics> = None;
    let outcome = loop {
        let sensed = world.sense();
        let t = sensed.t;
        let tn = ns(t);
        node.set_clock(t);
        if let Some(s) = &sensed.scan {
            // Malformed input is counted by the node; the simulator's own never is.
            let _ = node.on_scan(s);
        }
        let _ = node.on_odom(&sensed.odom);
        let _ = node.on_wrench(&sensed.wrench);
        let _ = node.on_human_pose(&sensed.human_pose);
        for m in &sensed.buttons {
            let _ = node.on_button(m);
        }
        let mut prediction = None;
        if condition.predictor
            && let Some(p) = predictor.as_deref_mut()
        {
            let obs = Observation {
                time_s: t,
                pose: world.robot_pose(),
                velocity: world.velocity(),
                human_force_c: last_diag.as_ref().map_or(Vec2::zeros(), |d| d.human_force_c),
                env_force_norm: last_diag.as_ref().map_or(Vec2::zeros(), |d| d.env_force_norm),
                goal,
                scan: sensed.scan.as_ref(),
            };
            prediction = p.predict(&obs);
            if let Some(pr) = &prediction {
                let _ = node.on_prediction(pr);
            }
        }
        // --- control (10 Hz) ---
        let out = node.tick(t);
        world.record_tick(out.fallback.is_some());
        world.command([out.twist.linear.x, out.twist.angular.z]);
        if let Some(d) = &out.diagnostics {
            world.record_role(d.role);
        }
        // --- record, in time order within the tick ---
        let mut observed = |m: RunMessage, sink: &mut dyn FnMut(u64, RunMessage)| {
            if condition.predictor
                && let Some(p) = predictor.as_deref_mut()
            {
                p.observe(tn, &m);
            }
            sink(tn, m);
        };
        for m in sensed.messages() {
            observed(m, sink);
        }
        if let Some(p) = prediction {
            observed(RunMessage::Prediction(p), sink);
        }
        if let Some(d) = &out.diagnostics {
            observed(RunMessage::EnvForce(pia_control::env_force_msg(d, t)), sink);
            let g = goal;
            observed(RunMessage::Goal(sensors::pose_stamped(&Pose2::new(g.x, g.y, 0.0), t)), sink);
            observed(
                RunMessage::Diagnostics(StringMsg {
                    data: pia_control::tick_diagnostics(t, Some(d), out.fallback.as_ref(), out.hint).to_json(),
                }),
                sink,
            );
        }
        if let Some(r) = out.request {
            world.hear(&r);
            observed(RunMessage::Request(r), sink);
        }
        observed(RunMessage::CmdVel(out.twist), sink);
        last_diag = out.diagnostics;
        if let Some(o) = world.end() {
            break o;
        }
        // --- physics (100 Hz) ---
        if let Some(o) = world.advance() {
            break o;
        }
    };
    let (last, result) = world.finish(outcome, node.counters());
    sink(ns(result.duration_s), last);
    Ok(result)
}
