<?xml version="1.0" encoding="utf-8"?>
<scene version="3.0.0">
    <!-- phongref setup 'diffuse_ambient': Ambient plus Lambert diffuse, I = Ia·ka + Ip·kd·(N·L) (Foley eq. 16.5), coloured Od. -->
    <integrator type="classic">
        <rgb name="Ia" value="1.0, 1.0, 1.0" />
        <rgb name="background" value="0.0, 0.0, 0.0" />
        <boolean name="shadows" value="false" />
        <point name="eye" x="0.0" y="0.0" z="5.0" />
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="35.0" />
        <string name="fov_axis" value="x" />
        <float name="near_clip" value="1e-05" />
        <float name="far_clip" value="100000000.0" />
        <transform name="to_world">
            <lookat origin="0.0, 0.0, 5.0" target="0.0, 0.0, 0.0" up="0.0, 1.0, 0.0" />
        </transform>
        <film type="hdrfilm">
            <integer name="width" value="128" />
            <integer name="height" value="128" />
            <string name="pixel_format" value="rgb" />
            <string name="component_format" value="float32" />
            <rfilter type="box" />
        </film>
        <sampler type="stratified">
            <integer name="sample_count" value="4" />
            <boolean name="jitter" value="false" />
        </sampler>
    </sensor>
    <bsdf type="classic_phong" id="mat_clay">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="0.3" />
        <float name="kd" value="0.6" />
        <float name="ks" value="0.0" />
        <float name="n" value="1.0" />
        <rgb name="Od" value="0.9, 0.5, 0.3" />
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
    </bsdf>
    <emitter type="directional" id="light_0">
        <vector name="direction" x="1.0" y="-1.0" z="-1.0" />
        <rgb name="irradiance" value="1.0, 1.0, 1.0" />
    </emitter>
    <shape type="sphere" id="object_0">
        <point name="center" x="0.0" y="0.0" z="0.0" />
        <float name="radius" value="1.0" />
        <ref id="mat_clay" name="bsdf" />
    </shape>
</scene>
