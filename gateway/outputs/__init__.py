"""What hangs off a stream: recordings (CSV v1, MCAP) and their directory, MQTT, Foxglove."""
