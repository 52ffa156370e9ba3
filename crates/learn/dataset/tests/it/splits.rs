//! Splits by volunteer: every split gets a volunteer, too few is a named error, and a
//! seed gives the same split whatever the order or repetition of the names.

use pia_dataset::{Split, Splits, WindowConfig, WindowError};

fn names(n: usize) -> Vec<String> {
    (1..=n).map(|i| format!("v{i:02}")).collect()
}

#[test]
fn every_split_gets_a_volunteer_from_three_on() {
    let cfg = WindowConfig::default();
    for n in 3..30 {
        let s = Splits::by_volunteer(&names(n), &cfg).unwrap();
        assert!(!s.train.is_empty() && !s.val.is_empty() && !s.test.is_empty(), "{n}: {s:?}");
        assert_eq!(s.train.len() + s.val.len() + s.test.len(), n);
    }
    let s = Splits::by_volunteer(&names(13), &cfg).unwrap();
    assert_eq!((s.train.len(), s.val.len(), s.test.len()), (9, 2, 2));
}

#[test]
fn too_few_volunteers_is_a_named_error() {
    let cfg = WindowConfig::default();
    for n in 0..3 {
        assert!(matches!(Splits::by_volunteer(&names(n), &cfg), Err(WindowError::EmptySplit { .. })), "{n}");
    }
    let only_train = WindowConfig { train_fraction: 1.0, val_fraction: 0.0, test_fraction: 0.0, ..WindowConfig::default() };
    let s = Splits::by_volunteer(&names(1), &only_train).unwrap();
    assert_eq!(s.train, ["v01"]);
    assert!(matches!(Splits::by_volunteer(&names(0), &only_train), Err(WindowError::EmptySplit { split: Split::Train, .. })));
}

#[test]
fn seeded_and_duplicate_free() {
    let cfg = WindowConfig { split_seed: 11, ..WindowConfig::default() };
    let mut many = names(10);
    many.extend(names(10));
    let a = Splits::by_volunteer(&many, &cfg).unwrap();
    let b = Splits::by_volunteer(&names(10), &cfg).unwrap();
    assert_eq!(a, b);
    let other = Splits::by_volunteer(&names(10), &WindowConfig { split_seed: 12, ..cfg.clone() }).unwrap();
    assert_eq!(other.train.len(), a.train.len());
    assert!(a.of("v03").is_some());
    assert_eq!(a.of("nobody"), None);
}
