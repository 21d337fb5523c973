"""Reports and studies: summaries with intervals, paired tests, plots, markdown, stored studies and their tables.

- :mod:`~scenarios.report.stats`: Wilson intervals, exact McNemar, the Wilcoxon test of paired errors;
- :mod:`~scenarios.report.summary`: ``summary.json`` of a sweep (rates, intervals, error statistics,
  orderings against the thesis, robustness and extrapolation splits);
- :mod:`~scenarios.report.plots`: the thesis-style plots (matplotlib, imported when drawing);
- :mod:`~scenarios.report.markdown`: ``report.md`` and :func:`write_report`;
- :mod:`~scenarios.report.studies`: the studies of ``studies/index.toml`` and their stored records;
- :mod:`~scenarios.report.tables`: the table blocks of markdown files, rendered from stored records;
- :mod:`~scenarios.report.records`: two record files compared, stored records run again.
"""

from scenarios.report.markdown import (
    comparison_lines,
    extrapolation_lines,
    ordering_sentence,
    physics_sentences,
    render_markdown,
    robustness_lines,
    write_report,
)
from scenarios.report.plots import (
    MODEL_METHODS,
    make_plots,
    plot_boxes,
    plot_jerk,
    plot_model,
    plot_robustness,
    plot_success,
)
from scenarios.report.stats import (
    ALPHA,
    PAIR_KEYS,
    Z95,
    StatsError,
    compare_pair,
    comparison_sentence,
    episode_key,
    mcnemar_exact,
    paired_comparisons,
    paired_errors,
    wilson_interval,
)
from scenarios.report.summary import (
    METHOD_ORDER,
    METRIC_LABEL,
    METRICS,
    PROTO_LABEL,
    TASK_POINT_NAME,
    THESIS,
    extrapolation,
    failure_reason,
    find_comparison,
    method_color,
    methods_of,
    orderings,
    rate_text,
    robustness,
    summarize,
    swept_value,
    varied_label,
)

__all__ = ["ALPHA", "METHOD_ORDER", "METRICS", "METRIC_LABEL", "MODEL_METHODS", "PAIR_KEYS", "PROTO_LABEL",
           "StatsError", "TASK_POINT_NAME", "THESIS", "Z95", "compare_pair", "comparison_lines", "comparison_sentence",
           "episode_key", "extrapolation", "extrapolation_lines", "failure_reason", "find_comparison", "make_plots",
           "mcnemar_exact", "method_color", "methods_of", "ordering_sentence", "orderings", "paired_comparisons",
           "paired_errors", "physics_sentences", "plot_boxes", "plot_jerk", "plot_model", "plot_robustness",
           "plot_success", "rate_text", "render_markdown", "robustness", "robustness_lines", "summarize",
           "swept_value", "varied_label", "wilson_interval", "write_report"]
