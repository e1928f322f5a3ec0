"""Serving viewers: the one port (dashboard, `/ws`, `/healthz`), the fan-out hub, the wire messages, who may connect
and as what, connection slots, the static files and what a viewer may read of the operator's names."""
