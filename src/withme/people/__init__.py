"""People across frames: identities, re-identification by appearance, shot cuts."""
