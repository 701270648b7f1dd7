"""Cross-cutting helpers every part may use: path checks and atomic files, JSON and CSV writing, compiled-kernel caching, the stop flag of Ctrl-C / SIGTERM."""
