defaults:
  - channel_schema
  - _self_
name: perfect
