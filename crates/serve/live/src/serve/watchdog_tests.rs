use super::*;

fn tokens(s: &Session) -> usize {
    s.liveliness().get("pia/predictor/watchdog-test/**").wait().map(|r| r.iter().count()).unwrap_or(0)
}

/// Polls `f` every 20 ms for up to 10 s.
fn eventually(mut f: impl FnMut() -> bool) -> bool {
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(10) {
        if f() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    false
}

#[test]
fn a_stalled_loop_gives_its_token_up_and_comes_back_as_a_new_epoch() {
    let port = crate::free_loopback_port().unwrap();
    let session = crate::ZenohOptions::listening(&format!("tcp/127.0.0.1:{port}")).open().unwrap();
    let w = Watchdog::start(&session, "pia/predictor/watchdog-test/stall").unwrap();
    assert_eq!(w.beat(), None);
    assert!(!w.gave_up());
    assert_eq!(tokens(&session), 1);
    // The loop hangs while the process and its Zenoh threads live on.
    std::thread::sleep(STALL_LIMIT + Duration::from_millis(300));
    assert!(w.gave_up(), "nothing may be put after a stall");
    assert_eq!(tokens(&session), 0, "the token is given up");
    // It beats again: told of the change, and rejoins once the token is back.
    assert!(w.beat().is_some());
    assert!(eventually(|| w.beat() == Some(true) || (!w.gave_up() && tokens(&session) == 1)));
    assert!(!w.gave_up());
    assert_eq!(tokens(&session), 1);
}

#[test]
fn a_session_cut_off_from_every_link_gives_its_token_up_until_one_is_back() {
    let port = crate::free_loopback_port().unwrap();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let hub = crate::ZenohOptions::listening(&endpoint).open().unwrap();
    let session = crate::ZenohOptions::connecting(&endpoint).open().unwrap();
    assert_eq!(crate::wait_for_peers(&session, 1, Duration::from_secs(10)), 1);
    let w = Watchdog::start(&session, "pia/predictor/watchdog-test/cut").unwrap();
    let beating = |stop: &AtomicBool| {
        while !stop.load(Ordering::Relaxed) {
            let _ = w.beat();
            std::thread::sleep(Duration::from_millis(20));
        }
    };
    let stop = AtomicBool::new(false);
    let outcome = std::thread::scope(|s| {
        s.spawn(|| beating(&stop));
        let steps = || -> Result<(), &'static str> {
            eventually(|| tokens(&hub) == 1).then_some(()).ok_or("the hub never saw the token")?;
            let _ = hub.close().wait();
            eventually(|| w.gave_up()).then_some(()).ok_or("cut off, the service must put nothing")?;
            // The network is back: the token is declared again (a new member for the others).
            let hub = crate::ZenohOptions::listening(&endpoint).open().map_err(|_| "the hub did not reopen")?;
            eventually(|| !w.gave_up() && tokens(&hub) == 1).then_some(()).ok_or("the token never came back with the link")
        };
        let r = steps();
        stop.store(true, Ordering::Relaxed);
        r
    });
    outcome.unwrap();
}
