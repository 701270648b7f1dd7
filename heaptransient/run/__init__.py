"""Running a scene in time: ``simulate``, results and their status, diagnostics, trackers, resource checks."""
