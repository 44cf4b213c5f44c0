"""Analysis: statistics, message analysis and plots."""
