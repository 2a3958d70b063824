"""``fvs-rsi doctor``: the bring-up checks of a cell, one module per thing checked."""
