"""The data model: labels over time, study configurations, phases, poses, the table cells."""
