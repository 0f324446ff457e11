# Run config for healthyfoodsubs_splits_job in the cluster code location (pipelines/deploy/definitions.py),
# whose executor is dagster-k8s' k8s_job_executor: every split step of the run is its own Kubernetes Job (pod),
# up to max_concurrent at once, each asking for 2 cores and 12 GiB. The per-partition alternative needs no
# run config: a backfill of healthyfoodsubs_split makes one run, hence one pod, per split.
#   dagster job launch -w pipelines/deploy/workspace.yaml -j healthyfoodsubs_splits_job -c pipelines/deploy/k8s_executor.yaml
# (or paste it into the launchpad). tests/test_deploy.py validates it against the job's run config schema.
execution:
  config:
    max_concurrent: 10
    image_pull_policy: IfNotPresent
    env_config_maps:
      - nutri-atlas-env
    env_secrets:
      - nutri-atlas-secrets
    volumes:
      - name: nutri-atlas-home
        persistentVolumeClaim:
          claimName: nutri-atlas-home
    volume_mounts:
      - name: nutri-atlas-home
        mount_path: /mnt/nutri-atlas
    step_k8s_config:
      container_config:
        resources:
          requests: {cpu: "2", memory: 12Gi}
          limits: {memory: 16Gi}
ops:
  healthyfoodsubs_seeds:
    config:
      seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  healthyfoodsubs_split_step:
    config:
      epochs: 90
