# A campaign as a Kubernetes Indexed Job: one pod per shard, the shard from the pod's
# JOB_COMPLETION_INDEX; `completions` is the shard count N. The pods write to a volume
# every pod sees (here a PersistentVolumeClaim `hil-campaigns`, ReadWriteMany); when the
# Job is complete, merge from any pod or host that mounts it:
#
#   hil sweep merge --out /data/mc/merged /data/mc/shard-*-of-16
#
# The image must hold `hil` on PATH and the campaign file (build one with
# `cargo install --path hil` on a Rust image, then copy campaigns/). Not run in CI: there
# is no cluster here; the Slurm path is tested (scripts/test-slurm.sh).
apiVersion: batch/v1
kind: Job
metadata:
  name: hil-sweep-monte-carlo
spec:
  completionMode: Indexed
  completions: 16        # N shards
  parallelism: 16
  backoffLimit: 32       # a retried pod resumes its shard (--resume)
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: sweep
          image: registry.example/hil:latest
          resources:
            requests: { cpu: "1", memory: 256Mi }
          env:
            - name: SHARDS
              value: "16"
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec hil sweep /campaigns/monte_carlo_case1.toml
              --shard "${JOB_COMPLETION_INDEX}/${SHARDS}"
              --out "/data/mc/shard-${JOB_COMPLETION_INDEX}-of-${SHARDS}"
              --jobs 1 --resume
          volumeMounts:
            - { name: data, mountPath: /data }
      volumes:
        - name: data
          persistentVolumeClaim: { claimName: hil-campaigns }
