"""Tools built on the library that the library itself never imports: the simulated cell driven over
the bus (:mod:`tplfd.tools.simulated_cell`, the demo's run), the sample recording
(:mod:`tplfd.tools.sample_recording`) and the hand detector's training (:mod:`tplfd.tools.train_hands`)."""
