//! What the live end-to-end tests share: a lab of real processes over Zenoh (a
//! rendezvous on loopback or a `pia secure init` folder), their reports and
//! recordings, and the in-process run a lock-step run must equal.

#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

use pia_experiments::ServiceHook;
use pia_msgs::{RunMessage, Topics};
use pia_recordings::RunReader;
use pia_sim::{EpisodeOptions, EpisodeResult, RunCondition, RunId, Scenario, TraitRanges};
use serde_json::Value;
use zenoh::Wait;

pub const PIA: &str = env!("CARGO_BIN_EXE_pia");

/// A deadline only a real failure exceeds (a loaded 2-core machine included).
pub const PATIENCE: Duration = Duration::from_secs(300);

/// The key style of every lab unless a test picks one: `PIA_LIVE_KEYS` (`bridge`, the
/// default, or `rmw_zenoh`), so CI runs the live tests in both.
pub fn default_keys() -> &'static str {
    match std::env::var("PIA_LIVE_KEYS").as_deref() {
        Ok("rmw_zenoh") => "rmw_zenoh",
        Ok("bridge") | Err(_) => "bridge",
        Ok(other) => panic!("PIA_LIVE_KEYS={other:?}: expected bridge or rmw_zenoh"),
    }
}

/// A fresh folder for one test, removed when the test ends (passed or failed).
pub fn tmp(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("pia-live-{name}-")).tempdir().unwrap()
}

/// An untrained CNN-LSTM artifact (the plumbing does not care what it learned).
pub fn model() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| save_model("live-e2e-model", false, "e2e-untrained"))
}

/// An untrained CNN-LSTM artifact whose model id is `id` (to tell services apart by
/// their predictions), saved under the target folder once per id.
pub fn model_with_id(id: &str) -> PathBuf {
    save_model(&format!("live-e2e-model-{id}"), false, id)
}

/// An untrained CNN-LSTM with the uncertainty head, its head at zero: it predicts
/// persistence with a deviation of one normalised unit (5 N) per axis, unsure of the
/// route at every decision point (the `ask` condition's plumbing).
pub fn model_uncertain() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| save_model("live-e2e-model-uncertain", true, "e2e-untrained"))
}

/// An untrained CNN-LSTM that reads the partner's position and the robot's plan beside
/// each frame's scalars, with the window config that makes them (`dataset_manifest.json`).
pub fn model_with_inputs() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = save_model_as("live-e2e-model-inputs", false, "e2e-inputs", true);
        let manifest = serde_json::json!({
            "layout_version": pia_dataset::LAYOUT_VERSION,
            "config": { "inputs": ["partner", "plan"] },
        });
        std::fs::write(dir.join(pia_dataset::DATASET_MANIFEST_FILE), manifest.to_string()).unwrap();
        dir
    })
}

fn save_model(name: &str, uncertainty: bool, model_id: &str) -> PathBuf {
    save_model_as(name, uncertainty, model_id, false)
}

fn save_model_as(name: &str, uncertainty: bool, model_id: &str, with_inputs: bool) -> PathBuf {
    use burn::tensor::Device;
    use pia_model::{ARTIFACT_VERSION, Artifact, ArtifactMeta, CnnLstmConfig, Normalisation};
    // Shared by every test of this process (a static is never dropped): under the
    // target folder, replaced by the next run, not left in the system's temp folder.
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let device = Device::flex();
    let mut cfg = CnnLstmConfig::new().with_uncertainty(uncertainty);
    let inputs = if with_inputs { vec![pia_dataset::InputGroup::Partner, pia_dataset::InputGroup::Plan] } else { Vec::new() };
    cfg.scalar_features += pia_dataset::input_width(&inputs);
    // Metres in the base frame, and the plan's length left.
    let input_normalisation = with_inputs.then(|| pia_dataset::InputNormalisation {
        mean: vec![0.0; 5],
        std: vec![2.0, 2.0, 3.0, 3.0, 5.0],
        frames: 0,
    });
    let model = if uncertainty { cfg.init(&device).with_zero_head() } else { cfg.init(&device) };
    let meta = ArtifactMeta {
        artifact_version: ARTIFACT_VERSION,
        layout_version: pia_dataset::LAYOUT_VERSION,
        model_id: model_id.into(),
        normalisation: Normalisation {
            mean: [0.0; 12],
            std: [5.0, 5.0, 1.0, 1.0, 0.5, 0.5, 5.0, 2.0, 3.0, 3.0, 1.0, 1.0],
            frames: 0,
        },
        map_cells: 100,
        residual: pia_model::ResidualBase::Persistence,
        covariance_scale: None,
        covariance: None,
        inputs,
        input_normalisation,
        notes: Value::Null,
    };
    Artifact::save(&dir, &model, &cfg, &meta, None).unwrap();
    dir
}

pub struct Proc {
    pub name: String,
    pub child: Child,
}

impl Proc {
    pub fn spawn(name: &str, dir: &Path, args: &[&str]) -> Proc {
        Self::spawn_in(name, dir, args, Command::new(PIA))
    }

    /// As [`Proc::spawn`], every file it writes limited to `kib` KiB (`ulimit -f`, SIGXFSZ
    /// ignored: a write past it fails with EFBIG, as a full disk's fails with ENOSPC).
    pub fn spawn_file_limited(name: &str, dir: &Path, args: &[&str], kib: u64) -> Proc {
        let mut cmd = Command::new("bash");
        cmd.args(["-c", &format!("trap '' XFSZ; ulimit -f {kib}; exec \"$0\" \"$@\""), PIA]);
        Self::spawn_in(name, dir, args, cmd)
    }

    fn spawn_in(name: &str, dir: &Path, args: &[&str], mut cmd: Command) -> Proc {
        let log = std::fs::File::create(dir.join(format!("{name}.log"))).unwrap();
        let child =
            cmd.arg("-v").args(args).stdout(Stdio::null()).stderr(log).spawn().unwrap_or_else(|e| panic!("starting {name}: {e}"));
        Proc { name: name.to_string(), child }
    }

    pub fn alive(&mut self) -> bool {
        self.child.try_wait().unwrap().is_none()
    }

    pub fn kill9(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// SIGINT (the process writes its report and exits), then wait.
    pub fn interrupt(&mut self) {
        let _ = Command::new("kill").args(["-INT", &self.child.id().to_string()]).status();
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(60) {
            if !self.alive() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        panic!("{} did not stop on SIGINT", self.name);
    }

    /// Waits for the process to end; true if it succeeded.
    pub fn wait(&mut self, timeout: Duration) -> bool {
        let start = Instant::now();
        while start.elapsed() < timeout {
            if let Some(s) = self.child.try_wait().unwrap() {
                return s.success();
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        self.kill9();
        panic!("{} did not finish within {timeout:?}", self.name);
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

pub fn json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// The test's rendezvous: a session on a free loopback port every process connects to;
/// or, on the secure wire, a `pia secure init` folder whose robot role (the lab) is
/// the router every other process connects to over mutual TLS.
pub struct Lab {
    pub session: Option<zenoh::Session>,
    pub endpoint: String,
    pub secure: Option<PathBuf>,
    pub dir: PathBuf,
    /// `--keys` of every process: `bridge` or `rmw_zenoh`.
    pub keys: &'static str,
    /// `--ros-distro` of every process (rmw_zenoh's keys: `humble` writes no type hash).
    pub distro: &'static str,
    _tmp: tempfile::TempDir,
}

impl Lab {
    pub fn new(name: &str) -> Lab {
        let (session, endpoint) = pia_live::open_rendezvous(0).unwrap();
        let t = tmp(name);
        Lab {
            session: Some(session),
            endpoint,
            secure: None,
            dir: t.path().to_path_buf(),
            keys: default_keys(),
            distro: "jazzy",
            _tmp: t,
        }
    }

    /// A secure lab for robot `tiago`.
    pub fn secure(name: &str) -> Lab {
        Lab::secure_for(name, "tiago")
    }

    /// A secure lab: `pia secure init --robot ROBOT` on a free loopback port (the lab listens there).
    pub fn secure_for(name: &str, robot: &str) -> Lab {
        let t = tmp(name);
        let port = pia_live::free_loopback_port().unwrap();
        let endpoint = format!("tls/127.0.0.1:{port}");
        let secure = t.path().join("secure");
        let args = ["secure", "init", secure.to_str().unwrap(), "--listen", &endpoint, "--robot", robot];
        let out = Command::new(PIA).args(args).output().unwrap();
        assert!(out.status.success(), "pia secure init: {}", String::from_utf8_lossy(&out.stderr));
        Lab {
            session: None,
            endpoint,
            secure: Some(secure),
            dir: t.path().to_path_buf(),
            keys: default_keys(),
            distro: "jazzy",
            _tmp: t,
        }
    }

    /// The test's own session (a rendezvous lab only).
    pub fn session(&self) -> &zenoh::Session {
        self.session.as_ref().expect("a secure lab has no rendezvous: open a role with open_as")
    }

    /// The key style of its processes.
    pub fn style(&self) -> pia_msgs::KeyStyle {
        if self.keys == "rmw_zenoh" {
            pia_msgs::KeyStyle::RmwZenoh { domain: 0, humble: self.distro == "humble" }
        } else {
            pia_msgs::KeyStyle::Bridge
        }
    }

    /// `robot`'s keys in the lab's key style (default topics).
    pub fn keys_of(&self, robot: &str) -> pia_live::RobotKeys {
        pia_live::RobotKeys::styled(robot, &Topics::default(), self.style()).unwrap()
    }

    /// The same lab with every process for a robot on ROS 2 `distro`.
    pub fn with_distro(mut self, distro: &'static str) -> Lab {
        self.distro = distro;
        self
    }

    /// The same lab with every process on `keys` (`rmw_zenoh`: ROS 2's own keys).
    pub fn with_keys(mut self, keys: &'static str) -> Lab {
        self.keys = keys;
        self
    }

    /// How a process of `role` joins: the rendezvous, or its role's file; its key style.
    pub fn wire(&self, role: &str) -> Vec<String> {
        let mut w = match &self.secure {
            Some(d) => vec!["--zenoh-config".into(), d.join(format!("{role}.json5")).display().to_string()],
            None => vec!["--connect".into(), self.endpoint.clone()],
        };
        w.extend(["--keys", self.keys, "--ros-distro", self.distro].map(String::from));
        w
    }

    /// A session of this test holding `role`'s identity (a secure lab; waits for the lab to listen).
    pub fn open_as(&self, role: &str) -> zenoh::Session {
        let d = self.secure.as_ref().expect("a secure lab");
        zenoh::open(zenoh::Config::from_file(d.join(format!("{role}.json5"))).unwrap()).wait().unwrap()
    }

    pub fn serve(&self, extra: &[&str]) -> Proc {
        self.serve_model(model(), extra)
    }

    pub fn serve_model(&self, model: &Path, extra: &[&str]) -> Proc {
        let report = self.dir.join("serve.json");
        let mut args = vec!["serve", "--model", model.to_str().unwrap(), "--report", report.to_str().unwrap()];
        let wire = self.wire("serve");
        args.extend(wire.iter().map(String::as_str));
        args.extend(extra);
        Proc::spawn("serve", &self.dir, &args)
    }

    pub fn control(&self, robot: &str, condition: &str) -> Proc {
        let report = self.dir.join(format!("control_{robot}.json"));
        self.control_named(&format!("control_{robot}"), robot, condition, &report)
    }

    /// `pia control` with more flags.
    pub fn control_with(&self, robot: &str, condition: &str, extra: &[&str]) -> Proc {
        let report = self.dir.join(format!("control_{robot}.json"));
        self.control_spawn(&format!("control_{robot}"), robot, condition, &report, extra)
    }

    pub fn control_named(&self, name: &str, robot: &str, condition: &str, report: &Path) -> Proc {
        self.control_spawn(name, robot, condition, report, &[])
    }

    fn control_spawn(&self, name: &str, robot: &str, condition: &str, report: &Path, extra: &[&str]) -> Proc {
        let wire = self.wire("control");
        let mut args = vec!["control", "--robot", robot, "--scenario", "6", "--condition", condition, "--sim-time", "--report"];
        args.push(report.to_str().unwrap());
        args.extend(wire.iter().map(String::as_str));
        args.extend(extra);
        Proc::spawn(name, &self.dir, &args)
    }

    pub fn sim(&self, robot: &str, volunteer: usize, condition: &str, extra: &[&str]) -> Proc {
        self.sim_limited(robot, volunteer, condition, extra, None)
    }

    /// `pia sim --live`, its files limited to `kib` KiB when given ([`Proc::spawn_file_limited`]).
    pub fn sim_limited(&self, robot: &str, volunteer: usize, condition: &str, extra: &[&str], kib: Option<u64>) -> Proc {
        let out = self.dir.join(format!("sim_{robot}"));
        let v = volunteer.to_string();
        let mut args = vec![
            "sim",
            "--live",
            "--robot",
            robot,
            "--scenario",
            "6",
            "--volunteer",
            &v,
            "--condition",
            condition,
            "--out",
            out.to_str().unwrap(),
        ];
        let wire = self.wire("robot");
        args.extend(wire.iter().map(String::as_str));
        args.extend(extra);
        match kib {
            Some(kib) => Proc::spawn_file_limited(&format!("sim_{robot}"), &self.dir, &args, kib),
            None => Proc::spawn(&format!("sim_{robot}"), &self.dir, &args),
        }
    }

    pub fn result(&self, robot: &str) -> Value {
        json(&self.dir.join(format!("sim_{robot}/result.json")))
    }

    /// Counts the samples on `key` (and keeps the newest payload). A secure lab watches
    /// with the observer's identity, from a session opened in the background (it joins
    /// once the lab, the router, is up).
    pub fn watch(&self, key: &str) -> Watch {
        let w = Watch { count: Arc::new(AtomicU64::new(0)), newest: Arc::new(Mutex::new(Vec::new())), _sub: None, _bg: None };
        let (count, newest) = (w.count.clone(), w.newest.clone());
        let cb = move |s: zenoh::sample::Sample| {
            count.fetch_add(1, Ordering::SeqCst);
            *newest.lock().unwrap() = s.payload().to_bytes().into_owned();
        };
        match (&self.session, &self.secure) {
            (Some(session), _) => {
                let sub = session.declare_subscriber(key.to_string()).callback(cb).wait().unwrap();
                Watch { _sub: Some(sub), ..w }
            }
            (None, Some(dir)) => {
                let (path, key) = (dir.join("observer.json5"), key.to_string());
                let held: Held = Arc::default();
                let h = held.clone();
                std::thread::spawn(move || {
                    let session = zenoh::open(zenoh::Config::from_file(path).unwrap()).wait().unwrap();
                    let sub = session.declare_subscriber(key).callback(cb).wait().unwrap();
                    *h.lock().unwrap() = Some((session, sub));
                });
                Watch { _bg: Some(held), ..w }
            }
            (None, None) => unreachable!("a lab has a session or a secure folder"),
        }
    }
}

/// A background observer session and its subscriber, kept for the watch's life.
pub type Held = Arc<Mutex<Option<(zenoh::Session, zenoh::pubsub::Subscriber<()>)>>>;

pub struct Watch {
    pub count: Arc<AtomicU64>,
    pub newest: Arc<Mutex<Vec<u8>>>,
    _sub: Option<zenoh::pubsub::Subscriber<()>>,
    _bg: Option<Held>,
}

impl Watch {
    /// Waits until the watch's subscriber is declared (a background observer joins once
    /// the lab, the router, is up), so a count from here on misses nothing.
    pub fn joined(self) -> Watch {
        if let Some(held) = &self._bg {
            wait_until("the observer to join", || held.lock().unwrap().is_some());
        }
        self
    }
}

/// Waits until `cond` holds; panics with `what` after [`PATIENCE`].
pub fn wait_until(what: &str, mut cond: impl FnMut() -> bool) {
    let start = Instant::now();
    while !cond() {
        assert!(start.elapsed() < PATIENCE, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

pub fn messages(dir: &Path) -> Vec<(u64, RunMessage)> {
    let mcap = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).find(|p| p.extension().is_some_and(|x| x == "mcap"));
    let reader = RunReader::open(&mcap.expect("an MCAP")).unwrap();
    reader.messages(&Topics::default()).map(|m| m.unwrap()).map(|m| (m.log_time_ns, m.msg)).collect()
}

/// The in-process run `pia sim --live --scenario 6 --volunteer V --condition C` repeats
/// (cohort seed 7, run 0, default config), with the predictor service core in the loop.
pub fn in_process(volunteer: usize, condition: &str) -> (EpisodeResult, u64) {
    in_process_with(model(), volunteer, condition)
}

/// The in-process run of `volunteer` in `condition` with the predictor `model`, and its predictions.
pub fn in_process_with(model: &Path, volunteer: usize, condition: &str) -> (EpisodeResult, u64) {
    let scn = Scenario::load("6").unwrap();
    let cond = RunCondition::resolve(condition.parse().unwrap(), &scn);
    let vols = pia_sim::cohort(volunteer + 1, 7, &TraitRanges::default()).unwrap();
    let v = &vols[volunteer];
    let id = RunId { volunteer: v.id.clone(), condition: cond.label(&scn), seed: pia_sim::run_seed(v.seed, 0, &scn.name) };
    let mut hook = ServiceHook::load(model, &v.id).unwrap();
    let hook_ref: Option<&mut dyn pia_sim::PredictorHook> = if cond.predictor { Some(&mut hook) } else { None };
    let r = pia_sim::run_episode(&scn, v, &cond, &id, &EpisodeOptions::default(), hook_ref, &mut |_, _| {}).unwrap();
    (r, hook.counters().predictions)
}

/// Every measure of the run and its counts, exactly.
pub fn assert_same_run(live: &Value, reference: &EpisodeResult, what: &str) {
    let r = &live["result"];
    let f = |k: &str| r[k].as_f64().unwrap_or_else(|| panic!("{what}: result.{k}"));
    assert_eq!(r["outcome"], reference.outcome.as_str(), "{what}: outcome");
    for (k, want) in [
        ("duration_s", reference.duration_s),
        ("path_length_m", reference.path_length_m),
        ("mean_force_n", reference.mean_force_n),
        ("max_force_n", reference.max_force_n),
        ("mean_force_last25_n", reference.mean_force_last25_n),
        ("human_contact_s", reference.human_contact_s),
        ("bar_contact_s", reference.bar_contact_s),
    ] {
        assert_eq!(f(k), want, "{what}: {k}");
    }
    assert_eq!(r["fallbacks"].as_u64().unwrap(), reference.fallbacks, "{what}: fallbacks");
    assert_eq!(r["button_presses"].as_u64().unwrap(), u64::from(reference.button_presses), "{what}: presses");
    let roles: std::collections::BTreeMap<String, f64> = serde_json::from_value(r["role_fraction"].clone()).unwrap();
    assert_eq!(roles, reference.role_fraction, "{what}: roles");
    let routes: Vec<String> = serde_json::from_value(r["routes"].clone()).unwrap();
    assert_eq!(routes, reference.routes, "{what}: routes");
}
