# firmware_host: see DESIGN.md. Nothing to build here yet.
