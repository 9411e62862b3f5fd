"""The papers' figures of merit (``metrics``) and the reports: claims tables with their
classes, figures, the results index (``report``)."""
