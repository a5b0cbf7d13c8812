"""The v1 wire contract: message models, key expressions, codec, and the Bus interface."""
