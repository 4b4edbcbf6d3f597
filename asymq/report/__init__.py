"""Run directories → the paper's tables and figures (``python -m asymq.report``), and the Fig 2
toy experiment (``python -m asymq.report.toy``)."""
