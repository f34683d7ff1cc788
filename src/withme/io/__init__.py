"""Adapters at the edge: readers and writers of file formats, imported lazily."""
