"""Measuring gaze recordings: summary statistics and a classifier two-sample test."""
