//! The service's watchdog: its token given up when the loop stalls or the session loses its links, declared again as a new epoch once both are back.

use super::*;

/// How long the service loop may stall before its token is given up.
pub const STALL_LIMIT: Duration = Duration::from_millis(500);

/// Whether a loop that last beat at `last_ms` is past [`STALL_LIMIT`] at `now_ms`.
pub(super) fn overdue(now_ms: u64, last_ms: u64) -> bool {
    now_ms > last_ms + STALL_LIMIT.as_millis() as u64
}

/// Holds the service's token: gives it up when the loop stops beating for
/// [`STALL_LIMIT`] (a hung service's robots go to the others; its Zenoh threads alone
/// would keep the token alive) or when the session loses every link it had (the
/// router's view expired it: the others took its robots), and declares it again
/// once the loop beats and a link is back. Each change is a new epoch; the loop
/// that sees one serves nothing until it has settled again as a new member.
pub(super) struct Watchdog {
    shared: Arc<WatchdogState>,
    start: Instant,
    /// The epoch the loop last saw.
    seen: std::sync::atomic::AtomicU64,
    thread: Option<std::thread::JoinHandle<()>>,
}

pub(super) struct WatchdogState {
    token: std::sync::Mutex<Option<zenoh::liveliness::LivelinessToken>>,
    last_beat_ms: std::sync::atomic::AtomicU64,
    epoch: std::sync::atomic::AtomicU64,
    done: AtomicBool,
}

impl WatchdogState {
    /// Gives the token up (a new epoch) if held.
    pub(super) fn give_up(&self, why: &str) {
        if let Ok(mut slot) = self.token.lock()
            && slot.take().is_some()
        {
            self.epoch.fetch_add(1, Ordering::SeqCst);
            tracing::warn!("the service's token is given up: {why}");
        }
    }
}

impl Watchdog {
    pub(super) fn start(session: &Session, key: &str) -> Result<Self, LiveError> {
        let token = session
            .liveliness()
            .declare_token(key.to_owned())
            .wait()
            .map_err(|e| LiveError::zenoh(format!("liveliness {key}"), e))?;
        let shared = Arc::new(WatchdogState {
            token: std::sync::Mutex::new(Some(token)),
            last_beat_ms: std::sync::atomic::AtomicU64::new(0),
            epoch: std::sync::atomic::AtomicU64::new(0),
            done: AtomicBool::new(false),
        });
        let start = Instant::now();
        let (st, session, key) = (shared.clone(), session.clone(), key.to_owned());
        let links = |s: &Session| s.info().routers_zid().wait().count() + s.info().peers_zid().wait().count();
        let mut had_link = links(&session) > 0;
        let thread = std::thread::Builder::new()
            .name("serve-watchdog".into())
            .spawn(move || {
                while !st.done.load(Ordering::Relaxed) {
                    std::thread::sleep(Duration::from_millis(50));
                    let overdue = overdue(start.elapsed().as_millis() as u64, st.last_beat_ms.load(Ordering::Relaxed));
                    let links = links(&session);
                    had_link |= links > 0;
                    let cut_off = had_link && links == 0;
                    let held = st.token.lock().map(|t| t.is_some()).unwrap_or(true);
                    if held && (overdue || cut_off) {
                        st.give_up(if overdue { "the service loop stalled" } else { "every link of its session is gone" });
                    } else if !held && !overdue && !cut_off {
                        match session.liveliness().declare_token(key.clone()).wait() {
                            Ok(t) => {
                                if let Ok(mut slot) = st.token.lock() {
                                    *slot = Some(t);
                                }
                                st.epoch.fetch_add(1, Ordering::SeqCst);
                            }
                            Err(e) => tracing::warn!(%e, "declaring the service's token again failed"),
                        }
                    }
                }
            })
            .map_err(|_| LiveError::Panicked("the watchdog"))?;
        let w = Self { shared, start, seen: std::sync::atomic::AtomicU64::new(0), thread: Some(thread) };
        w.beat();
        Ok(w)
    }

    pub(super) fn now_ms(&self) -> u64 {
        self.start.elapsed().as_millis() as u64
    }

    /// The loop is alive. `Some(held)` when the token changed since the last beat
    /// (given up, or declared again: the loop withdraws, and rejoins if held). A loop
    /// that finds itself overdue (the whole process was paused, the watchdog's thread
    /// with it) gives the token up itself: it cannot know what the others did meanwhile.
    pub(super) fn beat(&self) -> Option<bool> {
        let now = self.now_ms();
        let before = self.shared.last_beat_ms.swap(now, Ordering::SeqCst);
        if overdue(now, before) {
            self.shared.give_up("the service loop was paused");
        }
        let epoch = self.shared.epoch.load(Ordering::SeqCst);
        if self.seen.swap(epoch, Ordering::SeqCst) == epoch {
            return None;
        }
        Some(self.shared.token.lock().map(|t| t.is_some()).unwrap_or(false))
    }

    /// Whether this pass must put nothing: the token is not held, changed since the
    /// loop's last beat, or the loop is overdue (a pass that stalled part-way: its
    /// robots may be the others' now).
    pub(super) fn gave_up(&self) -> bool {
        self.shared.epoch.load(Ordering::SeqCst) != self.seen.load(Ordering::SeqCst)
            || overdue(self.now_ms(), self.shared.last_beat_ms.load(Ordering::SeqCst))
            || !self.shared.token.lock().map(|t| t.is_some()).unwrap_or(false)
    }
}

impl Drop for Watchdog {
    fn drop(&mut self) {
        self.shared.done.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
