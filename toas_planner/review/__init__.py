"""Offline review: figures and summaries from recorded bags and plan comparisons.

Modules
-------
bag_data
    Arrays of one execution read from its bag (no ROS needed).
metrics
    Limit ratios, the limit set a plan was made for, lateness, derivatives.
figures
    The Figure 7/8/9 and tracking-error PNGs (matplotlib, Agg).
report
    :func:`~toas_planner.review.report.write_report`: all figures of a bag
    plus ``summary.md``.
compare_plot
    :func:`~toas_planner.review.compare_plot.plot_comparison`: the Figure 7
    overlay of several methods' plans.
"""
