"""Networks only: they know nothing of schedules, files or training loops."""
