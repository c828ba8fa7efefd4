"""The air and the sensors: mean wind, Dryden turbulence, gusts, the FCC's sensor models."""
