"""Speed measurements (not tests): each writes JSON and a PNG, timed against a baseline in-process."""
