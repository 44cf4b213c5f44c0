defaults:
  - channel_schema
  - _self_
# AWGN on power-normalised messages; sigma2 = 10^(-snr_db/10). Give snr_db or sigma2, not both.
name: awgn
snr_db: 10.0
