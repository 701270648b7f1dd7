"""Run directories: writing while a run goes, checkpoints and resume, the checking readers."""
