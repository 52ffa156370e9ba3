//! The node's inputs: each message checked (stamp, order, plausible values) and held for the next tick; a message that fails is refused by name and counted, the node's state kept.

use super::*;

impl ControlNode {
    pub(super) fn order<T>(&mut self, topic: &'static str, held: &Option<(f64, T)>, t: f64) -> Result<(), NodeError> {
        if let Some((newest, _)) = held
            && t < *newest
        {
            self.counters.out_of_order += 1;
            return Err(NodeError::OutOfOrder { topic, stamp_s: t, newest_s: *newest });
        }
        Ok(())
    }

    pub(super) fn malformed(&mut self, e: NodeError) -> Result<(), NodeError> {
        self.counters.malformed += 1;
        Err(e)
    }

    /// Refuses a message whose `field` has a value beyond `limit` (counted).
    pub(super) fn plausible(
        &mut self,
        topic: &'static str,
        field: &'static str,
        vs: &[f64],
        limit: f64,
    ) -> Result<(), NodeError> {
        match beyond(vs, limit) {
            None => Ok(()),
            Some(value) => {
                self.counters.implausible += 1;
                Err(NodeError::Implausible { topic, field, value, limit })
            }
        }
    }

    /// A new LiDAR scan (its header stamp is its time).
    pub fn on_scan(&mut self, msg: &LaserScan) -> Result<(), NodeError> {
        let t = self.stamp("scan", &msg.header.stamp)?;
        let vals = [msg.angle_min, msg.angle_increment, msg.range_min, msg.range_max];
        if vals.iter().any(|v| !v.is_finite()) {
            return self.malformed(NodeError::NotFinite { topic: "scan", field: "angle/range limits" });
        }
        if msg.range_min < 0.0 || msg.range_max < msg.range_min {
            return self.malformed(NodeError::BadScan("need 0 <= range_min <= range_max".into()));
        }
        self.plausible("scan", "range_max", &[f64::from(msg.range_max)], LIMITS.range_m)?;
        if msg.ranges.len() > LIMITS.beams {
            return self.malformed(NodeError::BadScan(format!("{} beams, at most {}", msg.ranges.len(), LIMITS.beams)));
        }
        self.order("scan", &self.scan.clone(), t)?;
        let [x, y, yaw] = self.cfg.laser_mount;
        let scan = Scan {
            angle_min: f64::from(msg.angle_min),
            angle_increment: f64::from(msg.angle_increment),
            range_min: f64::from(msg.range_min),
            range_max: f64::from(msg.range_max),
            ranges: msg.ranges.clone(),
            mount: Pose2::new(x, y, yaw),
        };
        self.scan = Some((t, scan));
        Ok(())
    }

    /// New odometry (pose in the odometry frame, taken as the world frame).
    pub fn on_odom(&mut self, msg: &Odometry) -> Result<(), NodeError> {
        let t = self.stamp("odom", &msg.header.stamp)?;
        let p = &msg.pose.pose;
        let tw = &msg.twist.twist;
        let q = &p.orientation;
        let ok = [p.position.x, p.position.y, q.x, q.y, q.z, q.w, tw.linear.x, tw.angular.z].iter().all(|v| v.is_finite());
        if !ok {
            return self.malformed(NodeError::NotFinite { topic: "odom", field: "pose/twist" });
        }
        self.plausible("odom", "pose.position", &[p.position.x, p.position.y], LIMITS.coordinate_m)?;
        self.plausible("odom", "twist.linear.x", &[tw.linear.x], LIMITS.linear_mps)?;
        self.plausible("odom", "twist.angular.z", &[tw.angular.z], LIMITS.angular_rps)?;
        self.order("odom", &self.odom.map(|(t, _, _)| (t, ())), t)?;
        let pose = Pose2::new(p.position.x, p.position.y, q.yaw());
        self.odom = Some((t, pose, Command { linear: tw.linear.x, angular: tw.angular.z }));
        Ok(())
    }

    /// A new wrist wrench (sensor frame).
    pub fn on_wrench(&mut self, msg: &WrenchStamped) -> Result<(), NodeError> {
        let t = self.stamp("wrist_ft", &msg.header.stamp)?;
        if !finite3(&msg.wrench.force) {
            return self.malformed(NodeError::NotFinite { topic: "wrist_ft", field: "wrench.force" });
        }
        let f = &msg.wrench.force;
        self.plausible("wrist_ft", "wrench.force", &[f.x, f.y, f.z], LIMITS.force_n)?;
        self.order("wrist_ft", &self.wrench.map(|(t, _)| (t, ())), t)?;
        self.wrench = Some((t, Vector3::new(f.x, f.y, f.z)));
        Ok(())
    }

    /// A new pose of the human (motion capture), to keep them out of the obstacles.
    pub fn on_human_pose(&mut self, msg: &PoseStamped) -> Result<(), NodeError> {
        let t = self.stamp("human_pose", &msg.header.stamp)?;
        let p = &msg.pose.position;
        if !(p.x.is_finite() && p.y.is_finite()) {
            return self.malformed(NodeError::NotFinite { topic: "human_pose", field: "pose.position" });
        }
        self.plausible("human_pose", "pose.position", &[p.x, p.y], LIMITS.coordinate_m)?;
        self.order("human_pose", &self.human.map(|(t, _)| (t, ())), t)?;
        self.human = Some((t, Vec2::new(p.x, p.y)));
        Ok(())
    }

    /// A goal from ROS (`geometry_msgs/PoseStamped`, RViz's goal tool) in the map's
    /// frame (`map`, or no frame): it replaces the goal.
    pub fn on_goal_pose(&mut self, msg: &PoseStamped) -> Result<(), NodeError> {
        self.stamp("goal_pose", &msg.header.stamp)?;
        if !matches!(msg.header.frame_id.as_str(), "" | "map" | "/map") {
            return self.malformed(NodeError::Frame { topic: "goal_pose", frame: msg.header.frame_id.clone() });
        }
        let p = &msg.pose.position;
        if !(p.x.is_finite() && p.y.is_finite()) {
            return self.malformed(NodeError::NotFinite { topic: "goal_pose", field: "pose.position" });
        }
        self.plausible("goal_pose", "pose.position", &[p.x, p.y], LIMITS.coordinate_m)?;
        self.goal = Some(Vec2::new(p.x, p.y));
        Ok(())
    }

    /// A map from ROS (`nav_msgs/OccupancyGrid`, map_server's): occupied and unknown
    /// cells become the planner's obstacles, in the map's frame; it replaces the map.
    pub fn on_map(&mut self, msg: &OccupancyGrid) -> Result<(), NodeError> {
        let i = &msg.info;
        let o = &i.origin;
        let view = OccupancyView {
            width: i.width as usize,
            height: i.height as usize,
            resolution: f64::from(i.resolution),
            origin: [o.position.x, o.position.y, o.orientation.yaw()],
            cells: &msg.data,
            occupied_threshold: 65,
        };
        let map = MapSpec::from_occupancy(&view).and_then(Map::new);
        match map {
            Ok(m) => {
                self.set_map(m);
                self.counters.maps += 1;
                Ok(())
            }
            Err(e) => self.malformed(NodeError::BadMap(e.to_string())),
        }
    }

    /// A button press. Ignored (and counted) when the condition has no buttons.
    pub fn on_button(&mut self, msg: &ButtonCommand) -> Result<(), NodeError> {
        let Ok(button) = msg.button() else {
            return self.malformed(NodeError::UnknownButton(msg.command));
        };
        if !self.cfg.condition.uses_buttons() {
            self.counters.ignored_buttons += 1;
            return Ok(());
        }
        let pressed_at = self.stamp("buttons", &msg.header.stamp)?;
        if self.buttons.len() >= LIMITS.buttons {
            // A flood of presses between two ticks: the first ones stand, the rest are dropped.
            return self.malformed(NodeError::TooManyPresses { limit: LIMITS.buttons });
        }
        let validity = f64::from(msg.validity_s);
        let validity_s = if validity.is_finite() && validity > 0.0 { Some(validity) } else { None };
        if matches!(button, Button::Left | Button::Middle | Button::Right) {
            self.route_pressed_at = Some(pressed_at);
        }
        if msg.in_reply_to != 0 {
            self.asker.on_reply(msg.in_reply_to, button, pressed_at, &mut self.counters);
        } else if self.cfg.condition.asks()
            && matches!(button, Button::Left | Button::Middle | Button::Right)
            && let (Some(map), Some((_, pose, _))) = (self.controller.map(), self.odom)
        {
            self.asker.settle(map, &pose, self.cfg.ask_radius_m);
        }
        self.buttons.push(ButtonPress { button, validity_s });
        Ok(())
    }

    /// A new prediction from the predictor service.
    pub fn on_prediction(&mut self, msg: &ForcePrediction) -> Result<(), NodeError> {
        if let Err(e) = msg.validate() {
            return self.malformed(NodeError::BadPrediction(e));
        }
        // The largest component stands for all of them: no copy at 10 Hz.
        let largest = msg.force_x.iter().chain(&msg.force_y).fold(0.0_f64, |m, v| m.max(f64::from(*v).abs()));
        self.plausible("prediction", "force", &[largest], LIMITS.force_n)?;
        let t = self.stamp("prediction", &msg.header.stamp)?;
        self.order("prediction", &self.prediction.as_ref().map(|(t, _)| (*t, ())), t)?;
        self.prediction = Some((t, msg.clone()));
        Ok(())
    }
}
