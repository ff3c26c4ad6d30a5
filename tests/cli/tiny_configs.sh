# Configs small enough for the CLI tests, sourced by them: a simulation that runs every stage in
# milliseconds a pose, and a network of a few thousand parameters (the model tests' tiny sizes).
tiny_sim_config() {  # FILE [RAYS]
  cat > "$1" <<JSON
{"rays": ${2:-400}, "duration_s": 0.08, "specular_order": 2, "synthesis": {"filter_length": 1023},
 "binaural": {"diffuse_directions": 16}, "camera": {"width": 48, "height": 27}, "recording": {"sensor": {"frames": 6000}}}
JSON
}
tiny_train_config() {  # FILE TRAINING_KEYS (JSON members, e.g. '"batch_size": 4, "epochs": 3')
  cat > "$1" <<JSON
{"model": {"output_size": 32, "latent_dim": 64, "encoder_channels": [8, 8, 16, 16, 32, 32, 32, 64],
  "spectrogram_channels": [4, 8, 8, 16, 16, 32, 32, 32],
  "rrdb_low_res": 8, "rrdb_nf": 8, "rrdb_gc": 4, "rrdb_blocks": 1, "disc_ndf": 8, "disc_layers": 3}, $2}
JSON
}
