//! The service's input side: each input admitted, stamp-checked and stored, and a robot's frame assembled when its sensors for a tick are in (or forced when they are late).

use super::*;

impl Service {
    /// Takes one message of `robot`'s topics. Returns `true` when it completed the robot's
    /// frame for a tick (the robot is due for a prediction). A message of a topic the
    /// service does not read ([`InputKind::of`]) is `Ok(false)`: not counted, not kept.
    ///
    /// # Errors
    /// [`InputError`] for a refused input (counted; the robot's state is kept).
    pub fn on_message(&mut self, robot: &str, msg: RunMessage) -> Result<bool, InputError> {
        match InputKind::of(&msg) {
            Some(kind) if self.reads(kind) => match msg {
                RunMessage::Diagnostics(d) => self.on_diagnostics(robot, &d.data),
                msg => self.on_input(robot, Input::Topic(kind, msg)),
            },
            _ => Ok(false),
        }
    }

    /// The controller's diagnostics of one tick: its time and its plan, for a model with
    /// the plan's inputs.
    fn on_diagnostics(&mut self, robot: &str, json: &str) -> Result<bool, InputError> {
        let kind = InputKind::Diagnostics.as_str();
        let parsed = pia_msgs::TickDiagnostics::from_json(json);
        let d = match parsed {
            Ok(d) => d,
            Err(e) => {
                self.counters.received += 1;
                self.counters.bad_cdr += 1;
                return Err(InputError::Unparsable { robot: robot.into(), kind, reason: e.to_string() });
            }
        };
        let stamp = match Time::from_secs_f64(d.t) {
            Ok(t) => t,
            Err(source) => {
                self.counters.received += 1;
                self.counters.bad_stamps += 1;
                return Err(InputError::BadStamp { robot: robot.into(), kind, source });
            }
        };
        // A route of more points than any planner gives is refused unread: a robot's
        // memory is bounded whatever its peers send.
        if let Some(n) = d.state.as_ref().map(|s| s.path.len()).filter(|n| *n > MAX_PLAN_POINTS) {
            self.counters.received += 1;
            self.counters.implausible += 1;
            return Err(InputError::Implausible { robot: robot.into(), kind, field: format!("plan of {n} points") });
        }
        let plan = d.state.and_then(|s| {
            let [x, y] = s.waypoint?;
            Some((Vec2::new(x, y), s.path.iter().map(|p| Vec2::new(p[0], p[1])).collect()))
        });
        self.on_input(robot, Input::Plan(stamp, plan))
    }

    /// Takes a reading of `robot`'s simulated clock (`<robot>/clock`): as
    /// [`Service::on_message`]; for a lock-step robot it says every sensor message up to
    /// that time has been sent.
    ///
    /// # Errors
    /// [`InputError`] for a refused reading (counted).
    pub fn on_clock(&mut self, robot: &str, clock: Clock) -> Result<bool, InputError> {
        self.on_input(robot, Input::Clock(clock))
    }

    fn on_input(&mut self, robot: &str, input: Input) -> Result<bool, InputError> {
        self.counters.received += 1;
        self.admit(robot)?;
        self.check_stamp(robot, &input)?;
        let kind = input.kind();
        let r = self.store(robot, input);
        if r.is_ok()
            && let Some(st) = self.robots.get_mut(robot)
        {
            st.kinds |= 1 << kind as u8;
        }
        match &r {
            Err(InputError::NonFinite { .. }) => self.counters.non_finite += 1,
            Err(InputError::Implausible { .. }) => self.counters.implausible += 1,
            Err(InputError::OutOfOrder { .. }) => self.counters.out_of_order += 1,
            _ => {}
        }
        r
    }

    /// Makes room for `robot` if it is new and every slot is taken.
    pub(super) fn admit(&mut self, robot: &str) -> Result<(), InputError> {
        if self.robots.contains_key(robot) || self.robots.len() < self.cfg.max_robots {
            return Ok(());
        }
        let victim = self
            .robots
            .iter()
            .filter(|(_, s)| !s.full_set())
            .min_by_key(|(_, s)| (s.kinds.count_ones(), s.last_seen))
            .map(|(r, _)| r.clone());
        match victim {
            Some(v) => {
                self.robots.remove(&v);
                self.stream.reset(&v);
                self.encode_ms.remove(&v);
                self.counters.evicted += 1;
                Ok(())
            }
            None => {
                self.counters.refused_robots += 1;
                Err(InputError::TooManyRobots { robot: robot.into(), max: self.cfg.max_robots })
            }
        }
    }

    /// Checks an input's stamp against the robot's clock as this service follows it: a
    /// valid time, not ahead by more than the tolerance. A `/clock` reading moves that
    /// clock only by plausible steps.
    pub(super) fn check_stamp(&mut self, robot: &str, input: &Input) -> Result<(), InputError> {
        let kind = input.kind().as_str();
        let stamp = match input {
            // Every topic the service reads is stamped.
            Input::Topic(_, m) => m.stamp().unwrap_or_default(),
            Input::Clock(c) => c.clock,
            Input::Plan(t, _) => *t,
        };
        if let Err(source) = stamp.validate() {
            self.counters.bad_stamps += 1;
            return Err(InputError::BadStamp { robot: robot.into(), kind, source });
        }
        let step = self.cfg.max_clock_step_s;
        // Admitted already; a robot's name is copied only when it is new (every input comes here).
        if !self.robots.contains_key(robot) {
            self.robots.insert(robot.to_string(), RobotState::default());
        }
        let Some(state) = self.robots.get_mut(robot) else { return Ok(()) };
        if let Input::Clock(c) = input {
            let guard = state.clock_guard.get_or_insert_with(|| ClockGuard::new(step, 3));
            return match guard.accept(c.clock.to_secs_f64()) {
                Ok(_) => Ok(()),
                Err(source) => {
                    self.counters.clock_refused += 1;
                    Err(InputError::Clock { robot: robot.into(), source })
                }
            };
        }
        if matches!(input, Input::Topic(InputKind::Goal, _)) {
            return Ok(()); // latched: its stamp orders nothing
        }
        let reference = match state.clock_guard.as_ref().and_then(ClockGuard::now) {
            Some(t) => Some((t * 1e9) as i64),
            None => self.clock.wall_ns(),
        };
        let tolerance = (self.cfg.future_tolerance_s * 1e9) as i64;
        if let Some(r) = reference
            && stamp.to_nanos() - r > tolerance
        {
            self.counters.future_stamps += 1;
            return Err(InputError::FromTheFuture {
                robot: robot.into(),
                kind,
                ahead_s: (stamp.to_nanos() - r) as f64 * 1e-9,
                clock: if state.clock_guard.is_some() { "its /clock" } else { "this machine's clock" },
            });
        }
        Ok(())
    }

    /// Counts a tick framed but not predicted: the transport's adapter found it late
    /// ([`ServiceCounters::shed`], or [`ServiceCounters::shed_kept`] when `kept`: a robot
    /// this service only keeps for a hand-over).
    pub fn count_shed(&mut self, kept: bool) {
        if kept {
            self.counters.shed_kept += 1;
        } else {
            self.counters.shed += 1;
        }
    }

    /// Counts a payload of a robot this service neither serves nor keeps
    /// ([`ServiceCounters::not_kept`]).
    pub fn count_not_kept(&mut self) {
        self.counters.received += 1;
        self.counters.not_kept += 1;
    }

    /// Counts `n` ticks predicted at a hand-over ([`ServiceCounters::handed_over`]).
    pub fn count_handed_over(&mut self, n: usize) {
        self.counters.handed_over += n as u64;
    }

    /// Counts `n` payloads its transport dropped unread (a full queue: a flood).
    pub fn count_queue_drops(&mut self, n: u64) {
        self.counters.received += n;
        self.counters.queue_dropped += n;
    }

    /// Counts a payload of `robot`'s `kind` key over [`MAX_INPUT_BYTES`], refused unread.
    pub fn refuse_oversize(&mut self, robot: &str, kind: InputKind, bytes: usize) -> InputError {
        self.counters.received += 1;
        self.counters.too_large += 1;
        InputError::TooLarge { robot: robot.into(), kind: kind.as_str(), bytes, max: MAX_INPUT_BYTES }
    }

    /// Counts a payload of `robot`'s `kind` key that its transport could not decode
    /// and returns the refusal (the robot's state is kept).
    pub fn refuse_payload(&mut self, robot: &str, kind: InputKind, source: CdrError) -> InputError {
        self.counters.received += 1;
        self.counters.bad_cdr += 1;
        InputError::BadCdr { robot: robot.into(), kind: kind.as_str(), source }
    }

    /// Decodes a CDR payload of `robot`'s `kind` key (a robot topic's by
    /// [`TopicKind::decode`](pia_msgs::TopicKind::decode), the one decoder every transport
    /// and reader calls; the clock by its own type) and takes it ([`Service::on_message`],
    /// [`Service::on_clock`]) or refuses it ([`Service::refuse_payload`]): what a
    /// transport adapter does with each sample.
    ///
    /// # Errors
    /// As [`Service::on_message`]; [`InputError::BadCdr`] for a payload that does not decode.
    pub fn on_payload(&mut self, robot: &str, kind: InputKind, payload: &[u8]) -> Result<bool, InputError> {
        if payload.len() > MAX_INPUT_BYTES {
            return Err(self.refuse_oversize(robot, kind, payload.len()));
        }
        if !self.reads(kind) {
            return Ok(false);
        }
        let decoded = match kind.topic_kind() {
            Some(topic) => topic.decode(payload).map(|m| Input::Topic(kind, m)),
            None => Clock::decode(payload).map(Input::Clock),
        };
        match decoded {
            Ok(Input::Topic(_, RunMessage::Diagnostics(d))) => self.on_diagnostics(robot, &d.data),
            Ok(input) => self.on_input(robot, input),
            Err(e) => Err(self.refuse_payload(robot, kind, e)),
        }
    }

    /// Checks `input` (finite, plausible as the windows require, in order) and stores it
    /// in `robot`'s queues, then tries the robot's pending tick.
    ///
    /// Why it is long: one `match` over the eight inputs, each arm the same three steps
    /// (check the values, check the order, store) for its own message, so that every
    /// refusal of every kind is made and counted in one place.
    pub(super) fn store(&mut self, robot: &str, input: Input) -> Result<bool, InputError> {
        let name = input.kind().as_str();
        let nonfinite = |field: &str| InputError::NonFinite { robot: robot.into(), kind: name, field: field.into() };
        // As the windows refuse them (`pia_dataset`'s extraction), so a frame the model
        // serves never holds a value no training window could.
        let limits = pia_forcemodel::LIMITS;
        let implausible = |field: &str| InputError::Implausible { robot: robot.into(), kind: name, field: field.into() };
        // A position (the goal's, the partner's): finite, then within the limits.
        let position = |x: f64, y: f64| match (finite(&[x, y]), limits.coordinates(&[x, y])) {
            (false, _) => Err(nonfinite("position")),
            (true, false) => Err(implausible("position")),
            (true, true) => Ok(Vec2::new(x, y)),
        };
        let order = |stamp: i64, newest: u64| InputError::OutOfOrder {
            robot: robot.into(),
            kind: name,
            stamp_ns: stamp,
            newest_ns: i64::try_from(newest).unwrap_or(i64::MAX),
        };
        let check_order = |stamp: i64, newest: Option<u64>| -> Result<u64, InputError> {
            match (u64::try_from(stamp), newest) {
                (Err(_), n) => Err(order(stamp, n.unwrap_or(0))),
                (Ok(s), Some(n)) if s <= n => Err(order(stamp, n)),
                (Ok(s), _) => Ok(s),
            }
        };
        let state = self.robots.entry(robot.to_string()).or_default();
        state.last_seen = Some(self.clock.now());
        match input {
            Input::Topic(_, RunMessage::Scan(s)) => {
                if !(s.angle_min.is_finite() && s.angle_increment.is_finite()) {
                    return Err(nonfinite("angle"));
                }
                let t = check_order(stamp_ns(&s.header.stamp), state.scans.back().map(|x| x.0))?;
                push_bounded(&mut state.scans, (t, s));
                self.try_pending(robot, false)
            }
            Input::Topic(_, RunMessage::WristFt(w)) => {
                let f = &w.wrench.force;
                if !finite(&[f.x, f.y, f.z]) {
                    return Err(nonfinite("force"));
                }
                if !limits.forces(&[f.x, f.y, f.z]) {
                    return Err(implausible("force"));
                }
                let t = check_order(stamp_ns(&w.header.stamp), state.wrench.back().map(|x| x.0))?;
                push_bounded(&mut state.wrench, (t, Vector3::new(f.x, f.y, f.z)));
                self.try_pending(robot, false)
            }
            Input::Topic(_, RunMessage::Odom(o)) => {
                let p = &o.pose.pose;
                let pose = Pose2::new(p.position.x, p.position.y, p.orientation.yaw());
                let (linear, angular) = (o.twist.twist.linear.x, o.twist.twist.angular.z);
                if !finite(&[pose.x, pose.y, pose.yaw, linear, angular]) {
                    return Err(nonfinite("pose or twist"));
                }
                if !limits.coordinates(&[pose.x, pose.y])
                    || linear.abs() > limits.linear_mps
                    || angular.abs() > limits.angular_rps
                {
                    return Err(implausible("pose or twist"));
                }
                let t = check_order(stamp_ns(&o.header.stamp), state.odom.back().map(|x| x.t))?;
                push_bounded(&mut state.odom, OdomSample { t, pose, linear, angular });
                self.try_pending(robot, false)
            }
            Input::Topic(_, RunMessage::Goal(g)) => {
                let v = position(g.pose.position.x, g.pose.position.y)?;
                // The goal is latched: a re-sent goal with an older stamp still replaces it.
                let t = u64::try_from(stamp_ns(&g.header.stamp)).unwrap_or(0);
                state.goal = Some((t, v));
                self.try_pending(robot, false)
            }
            Input::Topic(_, RunMessage::EnvForce(w)) => {
                let e = Vec2::new(w.wrench.force.x, w.wrench.force.y);
                let stamp = stamp_ns(&w.header.stamp);
                let checked = match (finite(&[e.x, e.y]), limits.forces(&[e.x, e.y])) {
                    (false, _) => Err(nonfinite("force")),
                    (true, false) => Err(implausible("force")),
                    (true, true) => check_order(stamp, state.env_newest),
                };
                let t = match checked {
                    Ok(t) => t,
                    Err(err) => {
                        // The tick is answered all the same: nobody waits for it in vain.
                        if let Ok(s) = u64::try_from(stamp) {
                            self.resolve(robot, s, Some(err.to_string()));
                        }
                        return Err(err);
                    }
                };
                state.env_newest = Some(t);
                // The tick before, if still waiting, is assembled with what there is.
                let earlier = self.try_pending(robot, true);
                if let Some(st) = self.robots.get_mut(robot) {
                    st.pending = Some((t, e, self.clock.now()));
                }
                let now = self.try_pending(robot, false)?;
                Ok(now || earlier.unwrap_or(false))
            }
            Input::Clock(c) => {
                let t = check_order(stamp_ns(&c.clock), state.clock)?;
                state.clock = Some(t);
                self.try_pending(robot, false)
            }
            Input::Topic(_, RunMessage::HumanPose(p)) => {
                let v = position(p.pose.position.x, p.pose.position.y)?;
                let t = check_order(stamp_ns(&p.header.stamp), state.human.back().map(|x| x.0))?;
                push_bounded(&mut state.human, (t, v));
                self.try_pending(robot, false)
            }
            Input::Plan(stamp, plan) => {
                if let Some((w, path)) = &plan
                    && (!limits.coordinates(&[w.x, w.y]) || path.iter().any(|p| !limits.coordinates(&[p.x, p.y])))
                {
                    return Err(implausible("plan"));
                }
                let t = check_order(stamp_ns(&stamp), state.diag_newest)?;
                state.diag_newest = Some(t);
                // A tick the controller stopped before it planned has no plan: a gap, held over as the windows hold it.
                if let Some((w, path)) = plan {
                    push_bounded(&mut state.plans, (t, w, path));
                }
                self.try_pending(robot, false)
            }
            // A topic the service does not read never becomes an `Input` ([`InputKind::of`]).
            Input::Topic(..) => Ok(false),
        }
    }

    /// Assembles `robot`'s pending tick if it can: `Ok(true)` when a frame was pushed.
    /// Not `forced`: a missing message may still come, so the tick keeps waiting —
    /// except that a lock-step robot's clock at or past the tick says its sensor
    /// messages are all in. The goal comes from the controller right after its
    /// environment force, so only `forced` gives up on it.
    pub(super) fn try_pending(&mut self, robot: &str, forced: bool) -> Result<bool, InputError> {
        let Some(state) = self.robots.get(robot) else { return Ok(false) };
        let Some((t, env, _)) = state.pending else { return Ok(false) };
        let sensors_final = forced || (state.lockstep && state.clock.is_some_and(|c| c >= t));
        let r = self.assemble(robot, t, env, Finality { sensors: sensors_final, goal: forced });
        match &r {
            Ok(None) => return Ok(false),
            Err(InputError::Gap { .. }) => self.counters.gaps += 1,
            Err(InputError::BadFrame { .. }) => self.counters.non_finite += 1,
            _ => {}
        }
        if let Some(s) = self.robots.get_mut(robot) {
            s.pending = None;
        }
        self.resolve(robot, t, r.as_ref().err().map(ToString::to_string));
        r.map(|pushed| pushed.is_some())
    }

    /// Assembles every pending tick that has waited longer than `max_wait` with
    /// what there is (a lost scan is held over, as the windows repair it). Returns
    /// the robots whose frame was pushed (due for a prediction); refusals are counted.
    pub fn flush_pending(&mut self, max_wait: std::time::Duration) -> Vec<String> {
        let now = self.clock.now();
        let waiting: Vec<String> = self
            .robots
            .iter()
            .filter(|(_, s)| {
                !s.lockstep && s.pending.is_some_and(|(_, _, since)| now.saturating_duration_since(since) >= max_wait)
            })
            .map(|(r, _)| r.clone())
            .collect();
        waiting.into_iter().filter(|r| matches!(self.try_pending(r, true), Ok(true))).collect()
    }

    /// True if some robot's tick waits for a sensor message on wall time (lock-step robots never do).
    pub fn has_pending(&self) -> bool {
        self.robots.values().any(|s| !s.lockstep && s.pending.is_some())
    }

    /// Builds and encodes `robot`'s frame for the tick at `t`; `Ok(None)` when a
    /// message is missing that may still come (`fin` says which cannot).
    ///
    /// As the training windows are repaired ([`pia_window::GapPolicy::Repair`]), a
    /// sensor message lost for at most `max_repair_frames` ticks is held over (once the
    /// tick is final), and so is a tick whose environment force never came: the
    /// skipped frames are filled with the held force and the sensors of their time,
    /// so one lost message does not restart the window (2 s without predictions).
    pub(super) fn assemble(&mut self, robot: &str, t: u64, env: Vec2, fin: Finality) -> Result<Option<()>, InputError> {
        let (dt, skew) = (self.window.dt_ns(), self.window.skew_ns());
        let repairable = self.window.gap_policy == pia_window::GapPolicy::Repair;
        let repair_ns = dt * self.window.max_repair_frames as u64 + skew;
        let limit = if repairable && fin.sensors { repair_ns } else { skew };
        let Some(state) = self.robots.get_mut(robot) else { return Ok(None) };
        // The plan comes from the controller after its environment force, as the goal does.
        let plan_final = fin.goal || state.plan_final(t, skew);
        let plan_limit = if repairable && plan_final { repair_ns } else { skew };
        let groups = &self.window.inputs;
        let (picked, goal) = match (state.picks(groups, t, skew, limit, plan_limit), state.goal) {
            (Ok(p), Some((_, goal))) => (p, goal),
            (r, _) => {
                let (missing, last) = match r {
                    Err(Missing::Sensor(topic)) => (topic, fin.sensors),
                    Err(Missing::Plan) => ("plan", plan_final),
                    Ok(_) => ("goal", fin.goal),
                };
                if !last {
                    return Ok(None);
                }
                state.last_frame = None;
                self.stream.forget(robot);
                return Err(InputError::Gap { robot: robot.into(), stamp_ns: t, missing });
            }
        };
        // A skipped tick leaves a hole in the window: filled as above, or else the
        // window restarts, as the windows never span longer gaps.
        if let Some(last) = state.last_frame
            && t > last + dt + skew
        {
            let skipped = (t - last + dt / 2) / dt - 1;
            let fill = match state.last_env {
                Some(held) if repairable && skipped as usize <= self.window.max_repair_frames => (1..=skipped)
                    .map(|m| state.picks(groups, last + m * dt, skew, repair_ns, repair_ns).map(|p| (last + m * dt, p)))
                    .collect::<Result<Vec<_>, _>>()
                    .ok()
                    .map(|ticks| (held, ticks)),
                _ => None,
            };
            match fill {
                Some((held, ticks)) => {
                    for (tm, p) in ticks {
                        self.push_frame(robot, tm, held, goal, p)?;
                        self.counters.repaired += 1;
                    }
                }
                None => {
                    state.last_frame = None;
                    self.stream.forget(robot);
                    self.counters.gaps += 1;
                }
            }
        }
        if self.push_frame(robot, t, env, goal, picked)? {
            self.counters.repaired += 1;
        }
        Ok(Some(()))
    }

    /// Encodes and pushes `robot`'s frame at `t` from the messages `picked`
    /// ([`RobotState::picks`]); true if one of them was held over (older than the skew).
    pub(super) fn push_frame(&mut self, robot: &str, t: u64, env: Vec2, goal: Vec2, picked: Picks) -> Result<bool, InputError> {
        let skew = self.window.skew_ns();
        let Some(state) = self.robots.get_mut(robot) else { return Ok(false) };
        let Picks { odom: io, wrench: iw, scan: is, human, plan } = picked;
        let old = |stamp: u64| stamp + skew < t;
        let held = old(state.odom[io].t)
            || old(state.wrench[iw].0)
            || old(state.scans[is].0)
            || human.is_some_and(|i| old(state.human[i].0))
            || plan.is_some_and(|i| old(state.plans[i].0));
        let odom = state.odom[io];
        let prev = io.checked_sub(1).map(|i| state.odom[i]);
        let bad = |field: &str| InputError::BadFrame { robot: robot.into(), stamp_ns: t, field: field.into() };
        let scalars = frame_scalars(&odom, prev.as_ref(), state.wrench[iw].1, env, goal, &self.window).map_err(bad)?;
        // The optional inputs, each group's in the window config's order, as the windows compute them.
        let mut inputs = Vec::with_capacity(self.window.input_width());
        for g in &self.window.inputs {
            match (g, human, plan) {
                (InputGroup::Partner, Some(i), _) => inputs.extend(partner_inputs(&odom.pose, state.human[i].1).map_err(bad)?),
                (InputGroup::Plan, _, Some(i)) => {
                    let (_, waypoint, path) = &state.plans[i];
                    inputs.extend(plan_inputs(&odom.pose, *waypoint, path).map_err(bad)?);
                }
                // Picked for every group the window has ([`RobotState::picks`]).
                _ => return Err(bad(g.as_str())),
            }
        }
        self.bits.fill(0);
        rasterise(&state.scans[is].1, &self.window, &mut self.bits).map_err(bad)?;
        state.last_frame = Some(t);
        state.last_env = Some(env);
        let frame = AssembledFrame { stamp_ns: t, scalars, packed: self.bits.clone(), inputs };
        let occupied = frame.occupied_cells();
        let start = self.clock.now();
        let pushed = self.stream.push_occupied_with(robot, t, &occupied, scalars, &frame.inputs);
        state.newest = Some(frame);
        pushed?;
        self.encode_ms.insert(robot.to_string(), self.clock.now().saturating_duration_since(start).as_secs_f64() * 1e3);
        self.counters.frames += 1;
        Ok(held)
    }
}
