"""What a run leaves: writers, output folders, metrics, summaries and plots."""
