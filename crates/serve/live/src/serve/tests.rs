use super::*;

#[test]
fn a_pass_ends_on_time_while_a_producer_never_stops() {
    let (tx, rx) = mpsc::channel::<u64>();
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    let producer = std::thread::spawn(move || {
        let mut i = 0u64;
        while !s2.load(Ordering::Relaxed) {
            let _ = tx.send(i);
            i += 1;
        }
    });
    // Let a backlog build: the pass must end by its budget, not when the queue empties.
    std::thread::sleep(Duration::from_millis(50));
    // (Before the budget, this pass never ended: the producer keeps the queue full.)
    let taken = pass(&rx, Some(0), Duration::from_millis(5)).count();
    stop.store(true, Ordering::Relaxed);
    let _ = producer.join();
    assert!(taken > 1, "the waiting events are taken in the pass");
    assert!(rx.try_recv().is_ok(), "what came after the budget waits for the next pass");
}

#[test]
fn a_pass_without_a_first_event_takes_nothing() {
    let (tx, rx) = mpsc::channel::<u8>();
    tx.send(1).unwrap();
    assert_eq!(pass(&rx, None, Duration::from_secs(1)).count(), 0);
    assert_eq!(pass(&rx, Some(0), Duration::from_secs(1)).collect::<Vec<_>>(), vec![0, 1]);
}
