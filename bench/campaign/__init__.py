"""Campaigns: a study as data (:mod:`.spec`: the campaign file, its steps as ``bench`` argv) run by one
command, resumable (:mod:`.run`: the steps in order, the state file, done / stale / left)."""
