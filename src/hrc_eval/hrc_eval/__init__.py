"""hrc_eval: measuring runs of the hrc stack (headless experiment runner; recording, replay and
offline evaluation of bags arrive with issue 8)."""
