"""Session bring-up."""
