"""The Foxglove layout for a run's log, installed with mjchain
(`mjchain.assets.foxglove_layout`)."""
