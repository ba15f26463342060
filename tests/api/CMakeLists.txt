# goniod's HTTP API and its client.
