"""The one rollout driver (episode j on world j mod W with stream j) and its config."""
