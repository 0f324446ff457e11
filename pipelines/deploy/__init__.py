"""The cluster deployment: instance, Helm values, MLflow and the cluster code location (see dagster.yaml)."""
