# Kubernetes Indexed Job: 8 shards of one render, one GPU each (README, "Sharded renders").
#   kubectl apply -f tools/batch/shards-job.yaml
#   kubectl wait --for=condition=complete job/beatnote-shards --timeout=24h
#   kubectl apply -f tools/batch/merge-job.yaml
# With completionMode: Indexed, each pod gets JOB_COMPLETION_INDEX = 0..completions-1.
# The image holds beatnote and a Vulkan driver; /data is a ReadWriteMany volume that
# every pod (and the merge) mounts.
apiVersion: batch/v1
kind: Job
metadata:
  name: beatnote-shards
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimit: 8
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: render
          image: registry.example.com/beatnote:latest
          env:
            - name: SCENE
              value: /data/scenes/plane/scene.toml
            - name: OUT
              value: /data/out/plane
          command: ["sh", "-c"]
          args:
            - beatnote render "$SCENE" --out "$OUT" --shard "$JOB_COMPLETION_INDEX/8"
          resources:
            limits:
              nvidia.com/gpu: 1
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: beatnote-data
