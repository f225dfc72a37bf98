"""``legible reproduce``: the paper's evidence regenerated in one command.

On the shipped artefacts (or, with ``--retrain``, on planners trained afresh) it evaluates every
planner on held-out scenes (``planners.evaluate``), builds the study's clips under native and
equal timing, serves each study on a free local port with ``legible serve``, runs model
participants through it (``app.simulate``), and writes ``reports/<date>/report.html`` and
``report.md`` with PNG figures (Fig. 5, Fig. 7 predicted under both timings), the evaluation and
speed tables, and the paper's claims beside what the run measured, with paired statistics
across model participants and a verdict per claim and timing.

- ``config``: what a run does (one object; the defaults are the full run);
- ``cache``: each stage's output cached in the report folder, so a rerun skips finished stages;
- ``stages``: evaluation, learning curves, retraining;
- ``study_run``: clips, server, model participants for one study file;
- ``claims``: the paper's claims, the paired tests and the verdicts;
- ``figures`` and ``report``: the PNGs, the HTML and the Markdown;
- ``pipeline``: the stages in order, with progress.
"""
