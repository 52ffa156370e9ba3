//! Import of the authors' public dataset (HDF5): [`import_h5`].

use std::path::Path;

type BoxError = Box<dyn std::error::Error + Send + Sync + 'static>;

use hdf5_reader::{Dataset, Datatype, Hdf5File};

use crate::window_error::WindowError;
use crate::window_set::{RunSummary, Window, WindowSet};
use pia_window::{N_SCALARS, Split, WindowConfig};

/// The input datasets of a case, under `<case>/X`, and their second dimension.
const X_SCALARS: [(&str, std::ops::Range<usize>); 4] = [
    ("Human_force", pia_window::HUMAN_FORCE),
    ("SFM_force", pia_window::ENV_FORCE),
    ("Velocity", pia_window::VELOCITY),
    ("Distance_goal", pia_window::GOAL),
];
// The public file's groups are the contract's first eight features.
const _: () = assert!(X_SCALARS.len() * 2 == pia_window::N_PUBLIC_SCALARS);

/// Reads a dataset of any integer or float type as f64, in row-major order.
fn read_f64(ds: &Dataset) -> Result<Vec<f64>, BoxError> {
    fn conv<T: hdf5_reader::H5Type + Copy>(ds: &Dataset, f: impl Fn(T) -> f64) -> Result<Vec<f64>, BoxError> {
        Ok(ds.read_array::<T>().map(|a| a.iter().map(|v| f(*v)).collect())?)
    }
    match ds.dtype() {
        Datatype::FloatingPoint { size: 8, .. } => conv::<f64>(ds, |v| v),
        Datatype::FloatingPoint { size: 4, .. } => conv::<f32>(ds, f64::from),
        Datatype::FixedPoint { size, signed, .. } => match (size, signed) {
            (1, false) => conv::<u8>(ds, f64::from),
            (1, true) => conv::<i8>(ds, f64::from),
            (2, false) => conv::<u16>(ds, f64::from),
            (2, true) => conv::<i16>(ds, f64::from),
            (4, false) => conv::<u32>(ds, f64::from),
            (4, true) => conv::<i32>(ds, f64::from),
            (8, false) => conv::<u64>(ds, |v| v as f64),
            (8, true) => conv::<i64>(ds, |v| v as f64),
            _ => Err(format!("unsupported {size}-byte integer type").into()),
        },
        other => Err(format!("unsupported datatype {other:?}: expected integers or floats").into()),
    }
}

/// Sorts case ids numerically when they are numbers (`9` before `10`), by name otherwise.
fn natural_order(ids: &mut [String]) {
    ids.sort_by(|a, b| match (a.parse::<u64>(), b.parse::<u64>()) {
        (Ok(x), Ok(y)) => x.cmp(&y).then_with(|| a.cmp(b)),
        (Ok(_), Err(_)) => std::cmp::Ordering::Less,
        (Err(_), Ok(_)) => std::cmp::Ordering::Greater,
        (Err(_), Err(_)) => a.cmp(b),
    });
}

/// One case read from the file.
struct Case {
    maps: Vec<u8>,
    scalars: Vec<[f32; N_SCALARS]>,
    force: Vec<f32>,
    velocity: Vec<f32>,
}

/// Imports one file of the authors' public human-force dataset
/// (`train_dataset.h5`, `val_dataset.h5` or `test_dataset.h5`) as a window
/// set whose windows all belong to `split`.
///
/// Each sample is a group `<case_id>` with `X/Map` (`past × map_cells ×
/// map_cells`, 0 / 100: a value above 50 is occupied), `X/Human_force`,
/// `X/SFM_force`, `X/Velocity`, `X/Distance_goal` (`past × 2`) and
/// `Y/Human_future_force`, `Y/Future_velocity` (`future × 2`), of any integer
/// or float type; the shapes come from `cfg` (20, 100, 10 by default). The
/// map's first axis is taken as pia's `ix` (forward), its second as `iy`.
///
/// Cases are read in numeric order of their ids (name order for ids that
/// are not numbers). A case whose first `past − 1` frames are the previous
/// case's last `past − 1` frames (consecutive windows of one sequence)
/// shares them: only its newest frame is stored.
///
/// The samples carry no volunteer and no future frames: the file is one
/// "run" with volunteer `h5:<file stem>` and scenario `h5`, whose summary
/// lists the case id of each window. Normalisation statistics are computed
/// when `split` is [`Split::Train`]; for a validation or test file they are
/// left out: take them from the training set with
/// [`WindowSet::with_normalisation`] (or merge the sets).
///
/// # Errors
/// [`WindowError::Io`] if the file cannot be read; [`WindowError::H5`] for
/// an HDF5 error or a missing dataset, naming its path;
/// [`WindowError::H5Shape`] naming the case, the dataset path and the shape
/// found; [`WindowError::H5Empty`]; [`WindowError::NonFinite`] for a NaN or
/// infinite force, velocity or distance; [`WindowError::Config`].
///
/// Why it is long: the public dataset's layout read group by group (maps, forces,
/// scalars, targets) with each field's shape checked where it is read, so that a file
/// that breaks the layout is named at the field.
pub fn import_h5(path: &Path, split: Split, cfg: &WindowConfig) -> Result<WindowSet, WindowError> {
    cfg.validate()?;
    if !cfg.inputs.is_empty() {
        // The public dataset records neither the partner's position nor a plan.
        return Err(pia_window::ConfigError::Invalid {
            field: "inputs".into(),
            reason: "the public HDF5 files hold no optional inputs (the partner's position, the plan): import without them"
                .into(),
        }
        .into());
    }
    if !cfg.target_frame.is_own() {
        // Its targets are each future tick's force as measured, in that tick's frame.
        return Err(pia_window::ConfigError::Invalid {
            field: "target_frame".into(),
            reason: "the public HDF5 files hold each future force in its own tick's frame, without the poses to turn it: import with `target_frame = \"own\"`".into(),
        }
        .into());
    }
    // The HDF5 reader opens the file itself: a bounded regular file first.
    pia_files::check(path, pia_files::Kind::Recording)?;
    let h5 = |what: &str, source: BoxError| WindowError::H5 { path: path.to_owned(), what: what.to_owned(), source };
    let file = Hdf5File::open(path).map_err(|e| h5("opening the file", e.into()))?;
    let root = file.root_group().map_err(|e| h5("/", e.into()))?;
    let (mut cases, _) = root.member_names().map_err(|e| h5("/", e.into()))?;
    if cases.is_empty() {
        return Err(WindowError::H5Empty { path: path.to_owned() });
    }
    natural_order(&mut cases);
    let (past, future, cells) = (cfg.past, cfg.future, cfg.map_cells);
    let bits = cfg.map_bits();
    let map_bytes = cfg.map_bytes();
    let read = |case: &str, group: &str, name: &str, shape: &[usize]| -> Result<Vec<f64>, WindowError> {
        let dataset = format!("/{case}/{group}/{name}");
        let ds = file.dataset(&dataset).map_err(|e| h5(&dataset, e.into()))?;
        let expected: Vec<u64> = shape.iter().map(|&d| d as u64).collect();
        if ds.shape() != expected.as_slice() {
            return Err(WindowError::H5Shape {
                path: path.to_owned(),
                case: case.to_owned(),
                dataset,
                found: ds.shape().to_vec(),
                expected,
            });
        }
        let values = read_f64(&ds).map_err(|e| h5(&dataset, e))?;
        if values.len() != shape.iter().product::<usize>() {
            return Err(h5(&dataset, format!("{} values for shape {shape:?}", values.len()).into()));
        }
        Ok(values)
    };
    let finite = |case: &str, name: &str, values: &[f64], width: usize| -> Result<(), WindowError> {
        match values.iter().position(|v| !v.is_finite()) {
            None => Ok(()),
            Some(i) => Err(WindowError::NonFinite {
                run: format!("{} case {case}", path.display()),
                at: format!("row {}", i / width),
                field: name.to_owned(),
            }),
        }
    };
    let stem = path.file_stem().map_or_else(|| "h5".to_owned(), |s| s.to_string_lossy().into_owned());
    let volunteer = format!("h5:{stem}");
    let mut summary = RunSummary::new(path.display().to_string(), volunteer.clone(), "h5".into());
    summary.split = split;
    let mut set = WindowSet::empty(cfg.clone());
    for case in &cases {
        let map = read(case, "X", "Map", &[past, cells, cells])?;
        let mut c =
            Case { maps: vec![0u8; past * map_bytes], scalars: vec![[0f32; N_SCALARS]; past], force: vec![], velocity: vec![] };
        for k in 0..past {
            let frame = &map[k * bits..(k + 1) * bits];
            let packed = &mut c.maps[k * map_bytes..(k + 1) * map_bytes];
            for (i, v) in frame.iter().enumerate() {
                if *v > 50.0 {
                    packed[i / 8] |= 1 << (i % 8);
                }
            }
        }
        // The public dataset has the first eight features; the robot's pose (layout 2)
        // it does not record: those stay 0 for every frame (constant, so normalised to
        // 0 and uninformative: a model trained on them learns nothing from the pose).
        for (name, group) in X_SCALARS {
            let dataset = format!("/{case}/X/{name}");
            let v = read(case, "X", name, &[past, 2])?;
            finite(case, &dataset, &v, 2)?;
            for k in 0..past {
                c.scalars[k][group.start] = v[2 * k] as f32;
                c.scalars[k][group.start + 1] = v[2 * k + 1] as f32;
            }
        }
        for (name, out) in [("Human_future_force", &mut c.force), ("Future_velocity", &mut c.velocity)] {
            let v = read(case, "Y", name, &[future, 2])?;
            finite(case, &format!("/{case}/Y/{name}"), &v, 2)?;
            *out = v.iter().map(|x| *x as f32).collect();
        }
        // Consecutive windows of one sequence share past − 1 frames.
        let n = set.scalars.len();
        let shares = set.windows.last().is_some_and(|w| {
            let first = w.first_frame as usize;
            past > 1
                && first + past == n
                && set.scalars[first + 1..n] == c.scalars[..past - 1]
                && set.maps[(first + 1) * map_bytes..n * map_bytes] == c.maps[..(past - 1) * map_bytes]
        });
        let first = if shares { n + 1 - past } else { n };
        let from = if shares { past - 1 } else { 0 };
        let first = u32::try_from(first).map_err(|_| WindowError::TooManyFrames {
            run: path.display().to_string(),
            frames: first as u64,
            max: u64::from(u32::MAX),
        })?;
        set.maps.extend_from_slice(&c.maps[from * map_bytes..]);
        set.scalars.extend_from_slice(&c.scalars[from..]);
        set.windows.push(Window { first_frame: first, run: 0, split });
        set.future_force.extend_from_slice(&c.force);
        set.future_velocity.extend_from_slice(&c.velocity);
        summary.case_ids.push(case.clone());
    }
    summary.frames = (cases.len() * past) as u64;
    summary.windows = cases.len() as u64;
    set.runs.push(summary);
    set.splits.insert(split, &volunteer);
    if split == Split::Train {
        set.normalisation = set.compute_normalisation();
    }
    Ok(set)
}
