//! The predictor's pages (`docs/predictor-ablation.md`): its summary and its paired
//! tables recomputed from the committed campaigns' files.

use serde_json::Value;

use crate::figures::{json, page, pct, skill_cell};

/// A paired comparison's row as the page writes it: `| label | +x.x % [lo, hi] | n / N |`
/// (the typographic minus; `better` names the field counting the volunteers).
fn paired_row(s: &Value, label: &str, better: &str) -> String {
    let f = |v: &Value| format!("{:+.1}", v.as_f64().unwrap()).replace('-', "−");
    format!(
        "| {label} | {} % [{}, {}] | {} / {} |",
        f(&s["value"]),
        f(&s["ci95"][0]),
        f(&s["ci95"][1]),
        s[better],
        s["volunteers"]
    )
}

/// The network with the partner and the plan (`docs/predictor-ablation.md`): the paired
/// table is `compare.json`'s (each row's skill at 1 s with its interval, and the
/// volunteers better served), and the campaign's rows are a committed `cv.json`'s (checked
/// above with every quoted row).
#[test]
fn the_inputs_network_table_is_its_paired_comparison() {
    let text = page("docs/predictor-ablation.md");
    let cmp = json("docs/figures/predictor-inputs-net/compare.json");
    let summary = cmp["summary"].as_object().unwrap();
    let mut rows = 0;
    // The skills count the volunteers `better`; the error changes those better with the inputs.
    for (key, label, better) in [
        ("inputs_cnn_lstm_vs_plain_linear_skill_1s_pct", "the CNN-LSTM with them vs the plain ridge", "better"),
        ("inputs_cnn_lstm_vs_plain_mlp_skill_1s_pct", "the CNN-LSTM with them vs the plain MLP", "better"),
        ("inputs_mlp_vs_plain_linear_skill_1s_pct", "the MLP with them vs the plain ridge", "better"),
        ("inputs_mlp_vs_plain_mlp_skill_1s_pct", "the MLP with them vs the plain MLP", "better"),
        ("inputs_mlp_vs_inputs_linear_skill_1s_pct", "the MLP with them vs the ridge with them", "better"),
        (
            "cnn_lstm_error_change_inputs_vs_plain_pct",
            "the CNN-LSTM's error with them vs without",
            "volunteers_better_with_inputs",
        ),
        ("linear_error_change_inputs_vs_plain_pct", "the ridge's error with them vs without", "volunteers_better_with_inputs"),
    ] {
        let s = &summary[key];
        let row = paired_row(s, label, better);
        assert!(text.contains(&row), "docs/predictor-ablation.md lacks {row}");
        rows += 1;
    }
    assert_eq!(rows, 7);
}

/// The opening summary of `docs/predictor-ablation.md`, recomputed from the committed
/// campaigns: the verdict, the fresh cohort, the ablations and the inputs, each figure
/// from its own file. A rerun that moves one fails here until the summary says the new one.
#[test]
fn the_ablation_page_s_summary_is_the_committed_figures() {
    let text = page("docs/predictor-ablation.md");
    let summary = text.split("\n## ").next().unwrap().replace('\n', " ");
    let says = |t: &str| assert!(summary.contains(t), "the summary of docs/predictor-ablation.md does not say {t:?}");
    // Figures written with the typographic minus, as the page does.
    let minus = |s: String| s.replace('-', "−");
    let row = |file: &str, model: &str, base: &str| -> Value {
        json(file)["rows"].as_array().unwrap().iter().find(|r| r["model"] == model && r["base"] == base).unwrap().clone()
    };
    let select = "docs/figures/predictor-select/cv.json";
    let verdict = row(select, "cnn_lstm", "linear");
    says(&format!("**{}**", skill_cell(&verdict["skill"][9])));
    says(&format!("**{}** better than persistence", pct(&row(select, "cnn_lstm", "persistence")["skill"][9]["value"])));
    says(&format!("winning {} of 6 folds", verdict["folds_won"]));
    let fresh = json("docs/figures/predictor-select/fresh6b_evaluation.json");
    says(&format!(
        "**{}** and **{}**",
        skill_cell(&fresh["skill"]["cnn_lstm"]["linear"][9]),
        pct(&fresh["skill"]["cnn_lstm"]["persistence"][9]["value"])
    ));
    // The ablations: each campaign's own skill, and the paired error change.
    let change = |file: &str, key: &str| {
        let s = &json(file)["summary"][key];
        let ci = &s["ci95"];
        minus(format!(
            "{:+.1} % [{:+.1}, {:+.1}]",
            s["value"].as_f64().unwrap(),
            ci[0].as_f64().unwrap(),
            ci[1].as_f64().unwrap()
        ))
    };
    let skill_of = |file: &str, model: &str| pct(&row(file, model, "linear")["skill"][9]["value"]);
    says(&format!(
        "({}; its error {})",
        skill_of("docs/figures/predictor-nomap/cv.json", "cnn_lstm"),
        change("docs/figures/predictor-nomap/compare.json", "cnn_lstm_error_change_nomap_vs_map_pct")
    ));
    says(&format!(
        "({}; its error {} against global pooling)",
        skill_of("docs/figures/predictor-pool/cv.json", "cnn_lstm"),
        change("docs/figures/predictor-pool/compare.json", "cnn_lstm_error_change_pool3_vs_global_pct")
    ));
    says(&format!("an MLP over the same scalars reaches {}", skill_of("docs/figures/predictor-mlp/cv.json", "mlp")));
    // The inputs, measured with the MLP (numpy), then built in and cross-validated.
    let inputs = json("docs/figures/predictor-inputs/inputs.json");
    let measured = |name: &str| {
        inputs["rows"].as_array().unwrap().iter().find(|r| r["inputs"] == name && r["base"] == "mlp").unwrap().clone()
    };
    let both = measured("mlp+partner+route");
    let ci = &both["ci95"][9];
    says(&format!(
        "**{} [{:+.1}, {:+.1}]** to an MLP",
        pct(&both["skill"][9]),
        100.0 * ci[0].as_f64().unwrap(),
        100.0 * ci[1].as_f64().unwrap()
    ));
    says(&format!("the route the pair will take ({})", pct(&measured("mlp+oracle")["skill"][9])));
    let net = |key: &str| json("docs/figures/predictor-inputs-net/compare.json")["summary"][key]["value"].as_f64().unwrap();
    says(&format!("worth {:+.1} % to pia's MLP", net("inputs_mlp_vs_plain_mlp_skill_1s_pct")));
    says(&format!("({:+.1} % against the ridge)", net("inputs_mlp_vs_plain_linear_skill_1s_pct")));
    says(&format!(
        "(its error {})",
        change("docs/figures/predictor-inputs-net/compare.json", "cnn_lstm_error_change_inputs_vs_plain_pct")
    ));
    // The targets' frame: trained at t against the own-frame networks, both read at t; then the fresh cohort.
    let frame = change("docs/figures/predictor-frame/compare.json", "cnn_lstm_error_change_at_t_vs_own_as_read_pct");
    says(&format!("(its error **{frame}**)"));
    let fresh = change("docs/figures/predictor-frame/fresh.json", "cnn_lstm_error_change_at_t_vs_own_read_at_t_pct");
    says(&format!("scored once, no differently ({fresh})"));
}

/// The targets' frame table of `docs/predictor-ablation.md` is its three paired
/// comparisons (`docs/figures/predictor-frame/`): the campaign trained at t against the
/// own-frame networks as the controller reads them, those against their own targets, and
/// the two campaigns each against its own targets.
#[test]
fn the_targets_frame_table_is_its_paired_comparisons() {
    let text = page("docs/predictor-ablation.md");
    let mut rows = 0;
    for (file, key, label, better) in [
        (
            "compare.json",
            "cnn_lstm_error_change_at_t_vs_own_as_read_pct",
            "the network trained at t vs the own-frame network, both against the targets at t",
            "volunteers_better_with_at_t",
        ),
        (
            "compare.json",
            "linear_error_change_at_t_vs_own_as_read_pct",
            "the ridge fitted at t vs the own-frame ridge, both against the targets at t",
            "volunteers_better_with_at_t",
        ),
        (
            "compare_as_read.json",
            "cnn_lstm_error_change_own_as_read_vs_own_pct",
            "the own-frame network against the targets at t vs against its own",
            "volunteers_better_with_own_as_read",
        ),
        (
            "compare_as_read.json",
            "linear_error_change_own_as_read_vs_own_pct",
            "the own-frame ridge against the targets at t vs against its own",
            "volunteers_better_with_own_as_read",
        ),
        (
            "compare_own_targets.json",
            "cnn_lstm_error_change_at_t_vs_own_pct",
            "the network at t against its targets vs the own-frame network against its own",
            "volunteers_better_with_at_t",
        ),
        (
            "compare_own_targets.json",
            "linear_error_change_at_t_vs_own_pct",
            "the ridge at t against its targets vs the own-frame ridge against its own",
            "volunteers_better_with_at_t",
        ),
    ] {
        let s = &json(&format!("docs/figures/predictor-frame/{file}"))["summary"][key];
        let row = paired_row(s, label, better);
        assert!(text.contains(&row), "docs/predictor-ablation.md lacks {row}");
        rows += 1;
    }
    assert_eq!(rows, 6);
    // The replication: the fold models, scored again as they are, give the campaign's own figures.
    let read = json("docs/figures/predictor-frame/as_read.json");
    assert!(read["replication_max_rel_diff_1s"].as_f64().unwrap() < 1e-6, "as_read.py did not replicate cv.json");
}
