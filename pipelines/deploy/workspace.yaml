# The cluster code location for a deployment without the Helm chart (the chart's code server runs the same
# module: helm/values.yaml): `dagster-webserver -w pipelines/deploy/workspace.yaml`.
load_from:
  - python_module:
      module_name: pipelines.deploy.definitions
      location_name: nutri_atlas
