//! `/pia/state`: the controller's state per tick as JSON with a JSON schema (the
//! fields of [`pia_msgs::TickDiagnostics`]), so Foxglove's plots and the role timeline
//! read typed fields, not a string.

/// The schema's name on the channel.
pub const STATE_SCHEMA_NAME: &str = "pia_msgs/TickDiagnostics";

/// The JSON schema of [`pia_msgs::TickDiagnostics`] as serialised (a test checks that
/// every field the struct writes is described here).
pub const STATE_SCHEMA: &str = r##"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "pia_msgs/TickDiagnostics",
  "description": "One control tick of the pia controller (/pia/diagnostics, typed). Vectors are [x, y] in the map frame, SI units.",
  "type": "object",
  "required": ["t", "cmd"],
  "$defs": {
    "xy": { "type": "array", "items": { "type": "number" }, "minItems": 2, "maxItems": 2 },
    "xy_or_null": { "anyOf": [ { "$ref": "#/$defs/xy" }, { "type": "null" } ] },
    "number_or_null": { "type": ["number", "null"] }
  },
  "properties": {
    "schema": { "type": "integer", "description": "layout version" },
    "t": { "type": "number", "description": "tick time [s]" },
    "cmd": {
      "type": "object",
      "properties": { "linear": { "type": "number" }, "angular": { "type": "number" } },
      "required": ["linear", "angular"]
    },
    "fallback": {
      "type": ["object", "null"],
      "properties": {
        "fallback": { "enum": ["no_goal", "stale_sensor", "stale_prediction", "predictor_lost", "clock_ahead"] },
        "sensor": { "type": "string" },
        "age_s": { "$ref": "#/$defs/number_or_null" },
        "ahead_s": { "type": "number" }
      }
    },
    "hint": { "$ref": "#/$defs/xy_or_null" },
    "role": { "enum": ["collaborative", "neutral", "adversarial", "leader", "follower"] },
    "i_im": { "type": "number" },
    "phi_deg": { "$ref": "#/$defs/number_or_null" },
    "human_force_c": { "$ref": "#/$defs/xy" },
    "env_force_norm": { "$ref": "#/$defs/xy" },
    "task_force_norm": { "$ref": "#/$defs/xy" },
    "waypoint": { "$ref": "#/$defs/xy_or_null" },
    "path": { "type": "array", "items": { "$ref": "#/$defs/xy" } },
    "plan": { "enum": ["ok", "no_map", "no_route"] },
    "yielded_route": { "type": ["string", "null"] },
    "configuration": { "enum": ["side_by_side", "human_behind"] },
    "intentions": {
      "type": "array",
      "items": { "enum": ["take_control", "not_this_path", "change_configuration", "left", "middle", "right"] }
    },
    "stop": {
      "type": ["object", "null"],
      "properties": {
        "reason": { "enum": ["input_fault", "adversarial"] },
        "error": { "type": "string" },
        "for_s": { "type": "number" }
      }
    },
    "approach_limit": { "$ref": "#/$defs/number_or_null" },
    "approach_point": { "$ref": "#/$defs/xy_or_null" },
    "partner_behind": { "type": "boolean" },
    "virtual_obstacles": {
      "type": "array",
      "description": "virtual obstacles from the buttons: [x, y, radius] [m]",
      "items": { "type": "array", "items": { "type": "number" }, "minItems": 3, "maxItems": 3 }
    },
    "subgoals": { "type": "array", "description": "via points of a chosen route not yet passed [m]", "items": { "$ref": "#/$defs/xy" } }
  }
}"##;
