# models: see DESIGN.md. Nothing to build here yet.
