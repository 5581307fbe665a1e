"""The project's own asset files (the third-party asset manifest); installed as rgb_warp.asset_files."""
