"""hrc_eval: measuring runs of the hrc stack: the headless experiment runner, and recording,
replay and offline evaluation of bags."""
