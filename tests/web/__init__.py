"""Tests of the pages in a browser: the live view and the review."""
