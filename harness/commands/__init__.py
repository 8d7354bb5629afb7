"""One module per CLI verb; each defines register(subparsers). See harness/cli.py."""
