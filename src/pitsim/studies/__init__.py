"""Parameter studies: grids over scenario keys and the paper's figures."""
