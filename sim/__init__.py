"""The world outside the service: the KR 120 RSI emulator, the wall-and-hole scene and the
synthetic D435. It may import fvs_rsi's codec and pose math; fvs_rsi's cores never import sim."""
