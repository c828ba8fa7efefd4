"""Pictures and Rerun recordings, and the writer process behind --rrd."""
