# Joins the 8 parts of tools/batch/shards-job.yaml into /data/out/plane/plane.exr and
# plane.png, byte-identical to an unsharded render. Needs no GPU.
apiVersion: batch/v1
kind: Job
metadata:
  name: beatnote-merge
spec:
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: registry.example.com/beatnote:latest
          env:
            - name: SCENE
              value: /data/scenes/plane/scene.toml
            - name: OUT
              value: /data/out/plane
          command: ["sh", "-c"]
          args:
            - beatnote merge --scene "$SCENE" "$OUT"/plane.part-*-of-8.bin
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: beatnote-data
