defaults:
  - channel_schema
  - _self_
# Binary symmetric channel: each message bit flips with probability p_e.
name: bsc
p_e: 0.1
